"""The configuration as flat ROS parameters (``control.max_linear_m_s``, ``ros.cmd_type``...).

Parameters are declared from the dataclasses' fields, with their help texts and limits as
descriptions, and every change goes through :func:`vinenav.config.from_mapping`, so
a bad value is refused with the same message a bad YAML file gets.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vinenav.config import ConfigError, dump_yaml, flatten, parse, read_yaml
from vinenav.core.settings import VinenavConfig
from vinenav.ros.config import ROS1_DEFAULTS, STARTUP_ONLY, RosConfig

#: The prefix of the node's own settings among the parameters.
ROS_PREFIX = "ros"
#: The node name.
NODE_NAME = "vinenav"
#: The key of the shipped ROS 2 parameter file: every node it is given to, in any namespace
#: (a key ``vinenav:`` means ``/vinenav`` only: under ``__ns:=/robot`` rcl would skip it).
PARAMS_KEY = "/**"
#: Installed with the package: every parameter with its default.
PARAMS_FILE: Path = Path(__file__).resolve().parent / "params" / "vinenav.yaml"


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: dotted name, default, the Python type and a human description."""

    name: str
    default: Any
    kind: type
    description: str
    constraints: str
    read_only: bool
    #: the spec's bounds (``ge``/``gt`` and ``le``/``lt``) for a numeric key with both, as an
    #: inclusive range: what the ROS 2 node puts into its FloatingPointRange / IntegerRange
    #: (an open float bound is the range's edge; an open int bound the next integer inside)
    bounds: tuple[float, float] | None = None
    #: the allowed words of a choice key (empty: not a choice)
    choices: tuple[str, ...] = ()


@dataclass(frozen=True)
class NodeConfig:
    """Everything a node runs with."""

    planner: VinenavConfig
    ros: RosConfig


def _limits_text(meta: Mapping[str, Any]) -> str:
    words = {"ge": ">=", "gt": ">", "le": "<=", "lt": "<"}
    parts = [f"{op} {meta[k]}" for k, op in words.items() if k in meta]
    if "choices" in meta:
        parts.append("one of " + ", ".join(str(c) for c in meta["choices"]))
    return "; ".join(parts)


def _bounds(meta: Mapping[str, Any], kind: type) -> tuple[float, float] | None:
    if kind not in (int, float):
        return None
    low, high = meta.get("ge", meta.get("gt")), meta.get("le", meta.get("lt"))
    if low is None or high is None:
        return None
    if kind is int:
        low = math.floor(low) + 1 if "ge" not in meta else math.ceil(low)
        high = math.ceil(high) - 1 if "le" not in meta else math.floor(high)
        return (low, high)
    return (float(low), float(high))


def _specs(obj: Any, prefix: str, startup_only: frozenset[str]) -> list[ParamSpec]:
    hints = typing.get_type_hints(type(obj))
    out: list[ParamSpec] = []
    for f in dataclasses.fields(obj):
        name = f"{prefix}.{f.name}" if prefix else f.name
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            out.extend(_specs(value, name, startup_only))
            continue
        hint = hints[f.name]
        kind = tuple if typing.get_origin(hint) is tuple else hint
        help_text = str(f.metadata.get("help", ""))
        out.append(
            ParamSpec(
                name=name,
                default=list(value) if isinstance(value, tuple) else value,
                kind=kind,
                description=help_text,
                constraints=_limits_text(f.metadata),
                read_only=name in startup_only,
                bounds=_bounds(f.metadata, kind),
                choices=tuple(str(c) for c in f.metadata.get("choices", ())),
            )
        )
    return out


#: The ROS 1 node's starting point: its own topic names and Twist (ros.config.ROS1_DEFAULTS).
ROS1_CONFIG = NodeConfig(VinenavConfig(), ROS1_DEFAULTS)
#: Installed with the package for ROS 1: the plain layout, with ROS 1's defaults.
ROS1_PARAMS_FILE: Path = PARAMS_FILE.with_name("vinenav_ros1.yaml")


def param_specs(config: NodeConfig | None = None) -> list[ParamSpec]:
    """Every parameter, with ``config``'s values (the defaults if None) as defaults."""
    config = config or NodeConfig(VinenavConfig(), RosConfig())
    startup = frozenset(f"{ROS_PREFIX}.{k}" for k in STARTUP_ONLY)
    return _specs(config.planner, "", startup) + _specs(config.ros, ROS_PREFIX, startup)


def param_values(config: NodeConfig) -> dict[str, Any]:
    """The parameter values of ``config`` (tuples as lists, as ROS keeps them)."""
    return {s.name: s.default for s in param_specs(config)}


def nest(flat: Mapping[str, Any]) -> dict[str, Any]:
    tree: dict[str, Any] = {}
    for name, value in flat.items():
        node = tree
        *parents, leaf = name.split(".")
        for p in parents:
            child = node.setdefault(p, {})
            if not isinstance(child, dict):
                raise ConfigError(f"{name}: '{p}' is a value, not a section")
            node = child
        value = _rcl_word(name, value)
        node[leaf] = list(value) if isinstance(value, (tuple, list)) or _is_array(value) else value
    return tree


#: What rcl's YAML 1.1 parser makes of the unquoted words: ``cnn.cue: off`` in a ROS 2
#: parameter file arrives as the boolean False.
_RCL_BOOL_WORDS = {False: ("off", "no", "false"), True: ("on", "yes", "true")}


@functools.lru_cache(maxsize=1)
def _choice_words() -> dict[str, tuple[str, ...]]:
    return {s.name: s.choices for s in param_specs() if s.choices}


def _rcl_word(name: str, value: Any) -> Any:
    """A boolean given for a choice key back to the choice's word it was written as (the only
    word of that key the parser could have turned into that boolean); anything else as is."""
    if not isinstance(value, bool):
        return value
    words = [w for w in _choice_words().get(name, ()) if w in _RCL_BOOL_WORDS[value]]
    return words[0] if len(words) == 1 else value


def _is_array(value: Any) -> bool:
    # rclpy hands array parameters over as array.array
    return type(value).__name__ == "array"


def from_tree(tree: Mapping[str, Any]) -> NodeConfig:
    """A nested mapping (``{control: {...}, ros: {...}}``) to a validated NodeConfig."""
    loaded = parse(tree, ("planner", ROS_PREFIX))
    return NodeConfig(loaded["planner"], loaded[ROS_PREFIX])


def from_flat(flat: Mapping[str, Any]) -> NodeConfig:
    """Flat parameters (any subset; the rest keep their defaults) to a validated NodeConfig."""
    return from_tree(nest(flat))


def from_flat_lenient(
    flat: Mapping[str, Any], ros_defaults: RosConfig | None = None
) -> tuple[NodeConfig, str | None]:
    """Like :func:`from_flat`, but a bad section falls back to its defaults (``ros_defaults``
    for the ``ros`` one) and the error is returned, so a node started with a bad value stays
    up (stopped) and can be corrected."""
    errors: list[str] = []
    fallback = ros_defaults or RosConfig()
    try:
        tree = nest(flat)
    except ConfigError as exc:
        return NodeConfig(VinenavConfig(), fallback), str(exc)
    planner, ros = VinenavConfig(), fallback
    try:
        planner = parse(tree, ("planner",))["planner"]
    except ConfigError as exc:
        errors.append(str(exc))
    try:
        ros = parse(tree, (ROS_PREFIX,))[ROS_PREFIX]
    except ConfigError as exc:
        errors.append(str(exc))
    return NodeConfig(planner, ros), "; ".join(dict.fromkeys(errors)) or None


def apply_changes(
    current: NodeConfig, changes: Mapping[str, Any], started: bool = True
) -> NodeConfig:
    """``current`` with ``changes`` (flat names) applied; ConfigError with the reason if refused."""
    if started:
        for name in changes:
            if name.startswith(ROS_PREFIX + ".") and name[len(ROS_PREFIX) + 1 :] in STARTUP_ONLY:
                raise ConfigError(f"{name}: can only be set at start-up (restart the node)")
    flat = param_values(current)
    for name in changes:
        if name not in flat:
            raise ConfigError(f"{name}: unknown parameter")
    flat.update(changes)
    return from_flat(flat)


def load_params_file(path: str | Path, node_name: str = NODE_NAME) -> dict[str, Any]:
    """A parameter YAML as a nested mapping: the ROS 2 layout (``NODE: ros__parameters:``),
    also under ``/**``, or a plain one (the ROS 1 private namespace)."""
    data = read_yaml(path)
    for key in (node_name, f"/{node_name}", "/**"):
        section = data.get(key)
        if isinstance(section, dict) and "ros__parameters" in section:
            params = section["ros__parameters"]
            if not isinstance(params, dict):
                raise ConfigError(f"{path}: {key}.ros__parameters must be a mapping")
            return params
    return data


def params_yaml(config: NodeConfig | None = None, node_name: str | None = PARAMS_KEY) -> str:
    """The ROS 2 parameter file for ``config`` (defaults if None), help texts as comments,
    under the key ``node_name``; with None the plain layout (ROS 1's private namespace,
    ``rosparam load``)."""
    config = config or NodeConfig(VinenavConfig(), RosConfig())
    docs = {s.name: s for s in param_specs(config)}

    def note(name: str, _field: Any) -> str:
        if name not in docs:  # a section: its class docstring says what it is
            return ""
        spec_ = docs[name]
        text = spec_.description + (f" ({spec_.constraints})" if spec_.constraints else "")
        return text + (" [start-up only]" if spec_.read_only else "")

    head = f"{node_name}:\n  ros__parameters:\n" if node_name else ""
    pad = 4 if node_name else 0
    planner = dump_yaml(config.planner, comments=True, indent=pad, note=note)
    ros = dump_yaml(config.ros, comments=True, indent=pad + 2, prefix=ROS_PREFIX, note=note)
    return head + planner + " " * pad + f"{ROS_PREFIX}:\n" + ros


class ParamState:
    """The parameters as the middleware holds them, and the configuration they give.

    A node that started with a bad value keeps running stopped (:attr:`error` says why);
    then a change that does not touch the bad key is accepted, so it can be fixed in steps.
    """

    def __init__(self, flat: Mapping[str, Any], ros_defaults: RosConfig | None = None) -> None:
        self.flat: dict[str, Any] = {k: _plain(v) for k, v in flat.items()}
        self._ros_defaults = ros_defaults
        self.config, self.error = from_flat_lenient(self.flat, ros_defaults)

    def propose(self, changes: Mapping[str, Any]) -> str | None:
        """Apply ``changes`` if valid; the reason they were refused, or None if accepted."""
        changes = {k: _plain(v) for k, v in changes.items()}
        for name in changes:
            if name not in self.flat:
                return f"{name}: unknown parameter"
            if name.startswith(ROS_PREFIX + ".") and name[len(ROS_PREFIX) + 1 :] in STARTUP_ONLY:
                return f"{name}: can only be set at start-up (restart the node)"
        candidate = {**self.flat, **changes}
        try:
            config = from_flat(candidate)
        except ConfigError as exc:
            reason = str(exc)
            key = reason.split(":", 1)[0]
            ours = any(reason.startswith(n) or n.startswith(key + ".") for n in changes)
            if self.error is None or ours:
                return reason
            # Still broken by an older value: take the change, stay stopped.
            self.flat = candidate
            self.config, self.error = from_flat_lenient(candidate, self._ros_defaults)
            return None
        self.flat, self.config, self.error = candidate, config, None
        return None


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, (tuple, list)) or _is_array(value) else value


def flatten_tree(tree: Mapping[str, Any]) -> dict[str, Any]:
    """A nested mapping (a YAML file, ROS 1's ``~`` namespace) to flat dotted parameters."""
    return {name: _plain(value) for name, value in flatten(tree).items()}


if __name__ == "__main__":  # regenerate the shipped files: python -m vinenav.ros.params
    PARAMS_FILE.write_text(params_yaml(), encoding="utf-8")
    ROS1_PARAMS_FILE.write_text(params_yaml(ROS1_CONFIG, node_name=None), encoding="utf-8")
    print(f"wrote {PARAMS_FILE} and {ROS1_PARAMS_FILE}")
