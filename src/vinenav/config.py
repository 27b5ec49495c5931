"""Configuration: one frozen dataclass per component and one strict loader.

Every field may carry range metadata (``ge``, ``gt``, ``le``, ``lt``, ``choices``)
and a ``help`` text. :func:`from_mapping` refuses unknown keys, wrong types and
out-of-range values with a :class:`ConfigError` that names the dotted key and
the bad value, e.g. ``detector.far_ratio: 1.7 is above the maximum 1.0``.

A vinenav YAML file may hold any of the sections in :data:`SECTIONS` (the planner's
``camera:``, ``control:`` ... at the top level, ``sim:``, ``ros:``, ``train:``,
``autolabel:``, ``perturb:``). :func:`load` validates the sections a command uses, leaves
the others alone, and refuses a top-level key that belongs to no section; overrides
(``control.max_angular_rad_s=2``) go through :func:`replace_paths`, validated the same way.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
import re
import stat
import types
import typing
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any, TypeVar

import yaml

from vinenav.errors import ConfigError

T = TypeVar("T")


def spec(default: Any, help: str = "", **limits: Any) -> Any:
    """A dataclass field with a default, a help text and optional limits."""
    meta = {"help": help, **limits}
    if isinstance(default, (list, dict, set)):
        raise TypeError("use tuples for sequence defaults so configs stay immutable")
    return dataclasses.field(default=default, metadata=meta)


def _fmt(value: Any) -> str:
    return repr(value) if isinstance(value, str) else str(value)


def _check_limits(key: str, value: Any, meta: Mapping[str, Any]) -> None:
    if "choices" in meta and value not in meta["choices"]:
        choices = ", ".join(_fmt(c) for c in meta["choices"])
        raise ConfigError(f"{key}: {_fmt(value)} is not one of {choices}")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return
    if "ge" in meta and value < meta["ge"]:
        raise ConfigError(f"{key}: {_fmt(value)} is below the minimum {meta['ge']}")
    if "gt" in meta and value <= meta["gt"]:
        raise ConfigError(f"{key}: {_fmt(value)} must be greater than {meta['gt']}")
    if "le" in meta and value > meta["le"]:
        raise ConfigError(f"{key}: {_fmt(value)} is above the maximum {meta['le']}")
    if "lt" in meta and value >= meta["lt"]:
        raise ConfigError(f"{key}: {_fmt(value)} must be less than {meta['lt']}")


def _coerce(key: str, value: Any, hint: Any, allow_inf: bool = False) -> Any:
    """Check ``value`` against the type ``hint``; return it in the dataclass's form.

    Floats must be finite unless ``allow_inf`` (the field's ``allow_inf`` metadata; no
    shipped field sets it)."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(key, value, arg, allow_inf)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(
            errors[0] if len(errors) == 1 else f"{key}: {_fmt(value)} has the wrong type"
        )
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        if isinstance(value, hint):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(f"{key}: expected a mapping, got {_fmt(value)}")
        return from_mapping(hint, value, prefix=key)
    if origin is Mapping:  # a free-form record (e.g. a model's training metadata)
        if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
            raise ConfigError(f"{key}: expected a mapping with string keys, got {_fmt(value)}")
        return types.MappingProxyType(dict(value))  # read-only, like the frozen dataclass
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {_fmt(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(f"{key}[{i}]", v, args[0], allow_inf) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(
            _coerce(f"{key}[{i}]", v, a, allow_inf)
            for i, (v, a) in enumerate(zip(value, args, strict=True))
        )
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {_fmt(value)}")
        if value != value:  # NaN never makes sense in a configuration
            raise ConfigError(f"{key}: {_fmt(value)} is not a number")
        if not allow_inf and value in (math.inf, -math.inf):
            # +-inf passes every ``ge``/``le`` on one side and silently switches checks off
            # (an infinite principal point, gain or limit); a field may opt in with allow_inf.
            raise ConfigError(f"{key}: {_fmt(value)} is not finite")
        try:
            return float(value)
        except OverflowError as exc:  # an integer beyond the float range
            raise ConfigError(f"{key}: {_fmt(value)} is not finite") from exc
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {_fmt(value)}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {_fmt(value)}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {_fmt(value)}")
        return value
    if hint is Any:
        return value
    raise ConfigError(f"{key}: unsupported field type {hint!r}")  # pragma: no cover


def from_mapping(cls: type[T], data: Mapping[str, Any] | None, prefix: str = "") -> T:
    """Build the dataclass ``cls`` from ``data``, validating every key and value."""
    data = {} if data is None else data
    if not isinstance(data, Mapping):
        raise ConfigError(f"{prefix or '<root>'}: expected a mapping, got {_fmt(data)}")
    assert dataclasses.is_dataclass(cls)
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for name in data:
        if name not in fields:
            key = f"{prefix}.{name}" if prefix else str(name)
            known = ", ".join(sorted(fields))
            raise ConfigError(f"{key}: unknown key (known keys: {known})")
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        key = f"{prefix}.{name}" if prefix else name
        meta = fields[name].metadata
        coerced = _coerce(key, value, hints[name], bool(meta.get("allow_inf", False)))
        _check_limits(key, coerced, meta)
        kwargs[name] = coerced
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        # A __post_init__ check names its field (``key``), not where the dataclass sits.
        if exc.key is None or not prefix:
            raise
        raise ConfigError(exc.reason, key=f"{prefix}.{exc.key}") from exc
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{prefix or '<root>'}: {exc}") from exc


def to_mapping(obj: Any) -> Any:
    """A plain, YAML-ready view of a (nested) config dataclass."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_mapping(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_mapping(v) for v in obj]
    return obj


def replace_path(obj: T, dotted: str, value: Any, _prefix: str = "") -> T:
    """Return a copy of ``obj`` with the field at ``dotted`` (e.g. ``control.max_linear_m_s``)
    set to ``value``, validated like a YAML value."""
    return replace_paths(obj, {dotted: value}, _prefix.rstrip("."))


def replace_paths(obj: T, changes: Mapping[str, Any], prefix: str = "") -> T:
    """A copy of ``obj`` with every dotted field in ``changes`` set, validated once together
    (so ``lane.min_range_m`` and ``lane.max_range_m`` can move past each other)."""
    mapping = to_mapping(obj)
    for dotted, value in changes.items():
        node, done = mapping, prefix
        names = dotted.split(".")
        for i, name in enumerate(names):
            key = f"{done}.{name}" if done else name
            if not isinstance(node, dict):
                raise ConfigError(f"{done}: a value, not a section (cannot set {key})")
            if name not in node:
                raise ConfigError(f"{key}: unknown key (known keys: {', '.join(sorted(node))})")
            if i < len(names) - 1:
                node, done = node[name], key
        if isinstance(node[names[-1]], dict) and not isinstance(value, Mapping):
            raise ConfigError(f"{key}: a section, not a value (set one of its keys)")
        node[names[-1]] = value
    return from_mapping(type(obj), mapping, prefix=prefix)


# -- the sections of a vinenav YAML file -------------------------------------------------


@dataclass(frozen=True)
class Section:
    """A part of a vinenav YAML file and the dataclass that validates it.

    ``target`` is imported only when a command uses the section (``train`` needs torch).
    A section ``at_root`` has its fields as top-level keys (the planner's ``camera:``,
    ``control:`` ...); the others live under one top-level key, their name.
    """

    name: str
    target: str
    at_root: bool = False

    def cls(self) -> type:
        module, _, name = self.target.partition(":")
        found: type = getattr(importlib.import_module(module), name)
        return found

    def top_keys(self) -> tuple[str, ...]:
        """The top-level keys this section owns."""
        if not self.at_root:
            return (self.name,)
        return tuple(f.name for f in dataclasses.fields(self.cls()))


#: Every section a vinenav file may hold; a top-level key that none owns is refused.
SECTIONS: dict[str, Section] = {
    s.name: s
    for s in (
        Section("planner", "vinenav.core.settings:VinenavConfig", at_root=True),
        Section("sim", "vinenav.sim.config:SimConfig"),
        Section("ros", "vinenav.ros.config:RosConfig"),
        Section("train", "vinenav.training.train:TrainConfig"),
        Section("autolabel", "vinenav.datasets.autolabel:AutoLabelConfig"),
        Section("perturb", "vinenav.experiments.field_learning:PerturbConfig"),
    )
}


@cache
def _owners() -> dict[str, Section]:
    """Top-level key -> the section that owns it."""
    owners: dict[str, Section] = {}
    for section in SECTIONS.values():
        for key in section.top_keys():
            if key in owners:  # pragma: no cover - a programming error in SECTIONS
                raise AssertionError(f"top-level key {key!r} in two sections")
            owners[key] = section
    return owners


def _owner(key: str) -> Section:
    owners = _owners()
    if key not in owners:
        raise ConfigError(f"{key}: no such section (known sections: {', '.join(sorted(owners))})")
    return owners[key]


@dataclass(frozen=True)
class Loaded:
    """The validated sections a command asked for, and which dotted keys were given."""

    sections: Mapping[str, Any]
    given: frozenset[str] = frozenset()
    source: str = ""

    def __getitem__(self, name: str) -> Any:
        return self.sections[name]

    def gives(self, dotted: str) -> bool:
        """True if the file or an override set ``dotted`` or anything below it."""
        return any(k == dotted or k.startswith(dotted + ".") for k in self.given)


def _leaves(tree: Mapping[str, Any], prefix: str = "") -> set[str]:
    out: set[str] = set()
    for key, value in tree.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        out |= _leaves(value, name) if isinstance(value, Mapping) and value else {name}
    return out


def parse(tree: Mapping[str, Any], sections: Iterable[str]) -> Loaded:
    """The named ``sections`` of a vinenav mapping (a YAML file's content), validated;
    absent ones keep their defaults, known but unused ones are not looked at."""
    wanted = list(sections)
    for name in wanted:
        if name not in SECTIONS:
            raise ValueError(f"no configuration section {name!r} (known: {', '.join(SECTIONS)})")
    for key in tree:
        _owner(str(key))
    out: dict[str, Any] = {}
    for name in wanted:
        section = SECTIONS[name]
        if section.at_root:
            own = {k: v for k, v in tree.items() if _owner(str(k)) is section}
            out[name] = from_mapping(section.cls(), own)
        else:
            out[name] = from_mapping(section.cls(), tree.get(name), prefix=name)
    return Loaded(out, frozenset(_leaves(tree)))


def parse_assignment(text: str) -> tuple[str, Any]:
    """``"control.max_angular_rad_s=2"`` -> ``("control.max_angular_rad_s", 2)``; the value is
    read as a YAML scalar or flow list, as it would be in a file."""
    key, eq, raw = text.partition("=")
    key = key.strip()
    if not eq or not key or any(not part for part in key.split(".")):
        raise ConfigError(f"{text!r}: expected dotted.key=value (e.g. control.max_linear_m_s=0.5)")
    try:
        value = safe_yaml(raw) if raw.strip() else ""
    except ConfigError as exc:
        raise ConfigError(f"{key}: {exc}") from exc
    except (yaml.YAMLError, RecursionError, ValueError, OverflowError) as exc:
        raise ConfigError(f"{key}: {raw!r} is not a YAML value ({exc})") from exc
    return key, value


def apply_overrides(loaded: Loaded, overrides: Iterable[tuple[str, Any]]) -> Loaded:
    """``loaded`` with dotted overrides applied to the sections it holds, each section
    validated once; a key of no section, or of a section not loaded, is refused."""
    pairs = list(overrides)
    by_section: dict[str, dict[str, Any]] = {}
    for dotted, value in pairs:
        head, _, rest = dotted.partition(".")
        section = _owner(head)
        if section.name not in loaded.sections:
            raise ConfigError(
                f"{dotted}: the '{section.name}' section is not used here "
                f"(used: {', '.join(loaded.sections)})"
            )
        if not section.at_root and not rest:
            raise ConfigError(f"{dotted}: a section, not a value (set one of its keys)")
        by_section.setdefault(section.name, {})[rest if not section.at_root else dotted] = value
    sections = dict(loaded.sections)
    for name, changes in by_section.items():
        prefix = "" if SECTIONS[name].at_root else name
        sections[name] = replace_paths(sections[name], changes, prefix)
    return Loaded(sections, loaded.given | {d for d, _ in pairs}, loaded.source)


def load(
    path: str | Path | None,
    sections: Iterable[str],
    overrides: Sequence[tuple[str, Any]] = (),
) -> Loaded:
    """The named ``sections`` from the YAML file at ``path`` (all defaults if None), with
    ``overrides`` (see :func:`parse_assignment`) on top. File errors name the file."""
    tree = {} if path is None else read_yaml(path)
    try:
        loaded = parse(tree, sections)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc
    loaded = Loaded(loaded.sections, loaded.given, "" if path is None else str(path))
    return apply_overrides(loaded, overrides) if overrides else loaded


def sections_in(path: str | Path | None) -> list[str]:
    """The sections the file at ``path`` holds (refusing keys of none), in registry order."""
    tree = {} if path is None else read_yaml(path)
    try:
        present = {_owner(str(k)).name for k in tree}
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc
    return [name for name in SECTIONS if name in present]


#: The largest configuration file read (a real one is a few KiB): a bigger one is refused
#: before it is parsed, so a runaway file cannot take seconds and hundreds of MB.
MAX_YAML_BYTES = 1 << 20

# YAML 1.2's floats with an exponent and no dot (1e-3, 5E+1, -1.0e9 is already a 1.1 float):
# YAML 1.1, which PyYAML implements, reads them as strings.
_FLOAT_12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


#: The most values (YAML nodes) a configuration may hold (a real one has a few hundred): a
#: 1 MiB list would take 16 s and 300 MB to parse; this stops it in a fraction of a second.
MAX_YAML_NODES = 10_000


class _Loader(yaml.SafeLoader):
    """``yaml.safe_load``'s loader (no python tags) that also reads YAML 1.2 floats and stops
    at :data:`MAX_YAML_NODES` nodes."""

    nodes = 0

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node | None:
        self.nodes += 1
        if self.nodes > MAX_YAML_NODES:
            raise ConfigError(
                f"more than {MAX_YAML_NODES} values (a configuration holds a few hundred); refused"
            )
        return super().compose_node(parent, index)  # type: ignore[no-any-return]


# YAML 1.2 booleans: only true/false. YAML 1.1 also reads yes/no/on/off as booleans, so a
# choice such as `cnn.cue: off` would arrive as False and be refused as "not a string".
_BOOL = "tag:yaml.org,2002:bool"
_Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != _BOOL]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    _BOOL, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
# Appended after the int resolver, so 10 stays an int; only exponent forms reach it.
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+.0123456789"))


def safe_yaml(text: str) -> Any:
    """``text`` parsed like ``yaml.safe_load``, with YAML 1.2 floats; a duplicate mapping
    key raises ConfigError naming its dotted key and both lines."""
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _refuse_duplicates(node)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _refuse_duplicates(root: yaml.Node) -> None:
    # Iterative, each node once: 5000-deep nesting or an alias bomb cost no recursion or time.
    seen: set[int] = set()
    stack: list[tuple[yaml.Node, str]] = [(root, "")]
    while stack:
        node, where = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.SequenceNode):
            stack.extend((v, f"{where}[{i}]") for i, v in enumerate(node.value))
        elif isinstance(node, yaml.MappingNode):
            lines: dict[tuple[str, str], int] = {}
            for key_node, value_node in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":  # << takes keys on purpose
                    continue
                name = str(key_node.value) if isinstance(key_node, yaml.ScalarNode) else "?"
                dotted = f"{where}.{name}" if where else name
                line = key_node.start_mark.line + 1
                if isinstance(key_node, yaml.ScalarNode):
                    if (key_node.tag, name) in lines:
                        first = lines[(key_node.tag, name)]
                        raise ConfigError(
                            f"{dotted}: duplicate key (lines {first} and {line}); "
                            "each key may appear once"
                        )
                    lines[(key_node.tag, name)] = line
                stack.append((value_node, dotted))


def read_yaml(path: str | Path, max_bytes: int = MAX_YAML_BYTES) -> dict[str, Any]:
    """Read a YAML mapping (at most ``max_bytes``, a regular file), with errors that name the
    file; duplicate keys are refused and YAML 1.2 floats (``1e-3``) read as floats."""
    path = Path(path)
    text = _read_text(path, max_bytes)
    try:
        data = safe_yaml(text)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from exc
    except RecursionError as exc:
        raise ConfigError(f"{path}: not valid YAML (nested too deeply)") from exc
    except (ValueError, OverflowError) as exc:  # e.g. a 5000-digit int, a bad date
        raise ConfigError(f"{path}: not valid YAML ({exc})") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping, got {type(data).__name__}")
    return data


def _read_text(path: Path, max_bytes: int) -> str:
    """The UTF-8 text of the regular file ``path``; never blocks on a FIFO or a device and
    never reads more than ``max_bytes`` + 1 bytes."""
    try:
        # O_NONBLOCK: opening a FIFO waits for a writer otherwise (no effect on files).
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError as exc:
        raise ConfigError(f"{path}: configuration file not found") from exc
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read configuration file ({exc.strerror})") from exc
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise ConfigError(f"{path}: cannot read configuration file (Is a directory)")
        if not stat.S_ISREG(mode):
            raise ConfigError(f"{path}: not a regular file (a configuration is a YAML file)")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read configuration file ({exc.strerror})") from exc
    finally:
        os.close(fd)
    if len(raw) > max_bytes:
        raise ConfigError(
            f"{path}: larger than {max_bytes} bytes (a configuration is a few KiB); refused"
        )
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
            "a configuration is a YAML text file"
        ) from exc


#: A key's comment in :func:`dump_yaml`: (dotted name, field) -> text ("" for none).
NoteFn = Callable[[str, dataclasses.Field[Any]], str]


def _help_note(_name: str, f: dataclasses.Field[Any]) -> str:
    return str(f.metadata.get("help", ""))


def dump_yaml(
    obj: Any,
    comments: bool = False,
    *,
    indent: int = 0,
    prefix: str = "",
    note: NoteFn | None = None,
) -> str:
    """YAML for a (nested) config dataclass; with ``comments``, each key carries its help text
    (or what ``note`` says for it). ``indent`` spaces before every line; ``prefix`` is the
    dotted name of ``obj`` itself (for ``note``)."""
    if not comments:
        return yaml.safe_dump(to_mapping(obj), sort_keys=False, default_flow_style=None)
    lines: list[str] = []
    _emit(obj, indent, prefix, note or _help_note, lines)
    return "\n".join(lines) + "\n"


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested mapping as dotted names -> leaf values (``{"a": {"b": 1}}`` -> ``{"a.b": 1}``)."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, Mapping):
            out.update(flatten(value, name))
        else:
            out[name] = value
    return out


def _emit(obj: Any, indent: int, prefix: str, note_of: NoteFn, lines: list[str]) -> None:
    pad = " " * indent
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        name = f"{prefix}.{f.name}" if prefix else f.name
        text_note = note_of(name, f)
        note = f"  # {text_note}" if text_note else ""
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            doc = (type(value).__doc__ or "").strip().splitlines()
            if not note and doc:
                note = f"  # {doc[0]}"
            lines.append(f"{pad}{f.name}:{note}")
            _emit(value, indent + 2, name, note_of, lines)
            continue
        text = yaml.safe_dump(to_mapping(value), default_flow_style=True, width=1 << 30)
        text = text.removesuffix("...\n").strip()  # a bare scalar ends the document
        lines.append(f"{pad}{f.name}: {text}{note}")
