"""Configuration: one frozen dataclass per component and one strict loader.

Every field may carry range metadata (``ge``, ``gt``, ``le``, ``lt``, ``choices``)
and a ``help`` text. :func:`from_mapping` refuses unknown keys, wrong types and
out-of-range values with a :class:`ConfigError` that names the dotted key and
the bad value, e.g. ``detector.far_ratio: 1.7 is above the maximum 1.0``.

Other subpackages (sim, ros, classifier) define their own dataclasses and use the
same loader, so every YAML file in vinenav is validated the same way.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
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


def _coerce(key: str, value: Any, hint: Any) -> Any:
    """Check ``value`` against the type ``hint``; return it in the dataclass's form."""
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
                return _coerce(key, value, arg)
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
            return tuple(_coerce(f"{key}[{i}]", v, args[0]) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(
            _coerce(f"{key}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args, strict=True))
        )
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {_fmt(value)}")
        if value != value:  # NaN never makes sense in a configuration
            raise ConfigError(f"{key}: {_fmt(value)} is not a number")
        return float(value)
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
        coerced = _coerce(key, value, hints[name])
        _check_limits(key, coerced, fields[name].metadata)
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
    head, _, rest = dotted.partition(".")
    mapping = to_mapping(obj)
    if head not in mapping:
        raise ConfigError(f"{_prefix}{dotted}: unknown key")
    if rest:
        child = replace_path(getattr(obj, head), rest, value, f"{_prefix}{head}.")
        mapping[head] = to_mapping(child)
    else:
        mapping[head] = value
    return from_mapping(type(obj), mapping, prefix=_prefix.rstrip("."))


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping, with errors that name the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise ConfigError(f"{path}: configuration file not found") from exc
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read configuration file ({exc.strerror})") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping, got {type(data).__name__}")
    return data


def dump_yaml(obj: Any, comments: bool = False) -> str:
    """YAML for a (nested) config dataclass; with ``comments``, each key carries its help text."""
    if not comments:
        return yaml.safe_dump(to_mapping(obj), sort_keys=False, default_flow_style=None)
    lines: list[str] = []
    _emit(obj, 0, lines)
    return "\n".join(lines) + "\n"


def _emit(obj: Any, depth: int, lines: list[str]) -> None:
    pad = "  " * depth
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        note = f"  # {f.metadata['help']}" if f.metadata.get("help") else ""
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            doc = (type(value).__doc__ or "").strip().splitlines()
            if not note and doc:
                note = f"  # {doc[0]}"
            lines.append(f"{pad}{f.name}:{note}")
            _emit(value, depth + 1, lines)
            continue
        text = yaml.safe_dump(to_mapping(value), default_flow_style=True, width=1 << 30)
        text = text.removesuffix("...\n").strip()  # a bare scalar ends the document
        lines.append(f"{pad}{f.name}: {text}{note}")
