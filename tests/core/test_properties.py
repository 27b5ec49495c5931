"""Properties of the planner for any valid configuration and any input (hypothesis).

For every configuration drawn within the settings' own limits (the ``spec`` metadata of the
dataclasses, plus their cross-field rules) and any frame pair and stamp, garbage included,
:meth:`Planner.step` never raises and its command is finite and within the configuration's
control limits (0 <= linear <= max_linear_m_s, |angular| <= max_angular_rad_s); :meth:`plan`
raises nothing but :class:`FrameError` for bad input.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import typing
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from vinenav.config import ConfigError, from_mapping, to_mapping
from vinenav.core.camera import FOCAL_RANGE, PRINCIPAL_RANGE, Intrinsics
from vinenav.core.frames import DEFAULT_MAX_FRAME_PIXELS, FrameError
from vinenav.core.planner import Planner
from vinenav.core.settings import (
    CNN_COMMANDS,
    CnnControlConfig,
    LaneConfig,
    ObstacleConfig,
    VinenavConfig,
)
from vinenav.core.types import LABELS, Command, Source
from vinenav.synthetic.scenes import corridor_frame

#: Keep the examples small: frames of at most this many pixels a side.
SIDE = 40
FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# -- configurations from the specs ------------------------------------------------------


def _number(meta: dict[str, Any], default: float, integer: bool) -> st.SearchStrategy[Any]:
    """Any value within a field's limits; an open side is bounded near the default."""
    low = meta.get("ge", meta.get("gt"))
    high = meta.get("le", meta.get("lt"))
    span = max(abs(default), 1.0) * 10
    low = default - span if low is None else low
    high = default + span if high is None else high
    if integer:
        return st.integers(
            int(math.ceil(low)) + ("gt" in meta), int(math.floor(high)) - ("lt" in meta)
        )
    return st.floats(low, high, exclude_min="gt" in meta, exclude_max="lt" in meta, allow_nan=False)


@st.composite
def _intrinsics(draw: st.DrawFn) -> dict[str, Any]:
    # Cross-field: principal point and focal lengths relative to the size.
    fields = {f.name: f for f in dataclasses.fields(Intrinsics)}
    width = draw(_number(dict(fields["width"].metadata), 640, integer=True))
    height = draw(_number(dict(fields["height"].metadata), 480, integer=True))
    p_lo, p_hi = PRINCIPAL_RANGE
    f_lo, f_hi = FOCAL_RANGE
    return {
        "width": width,
        "height": height,
        "cx": draw(st.floats(p_lo * width, p_hi * width)),
        "cy": draw(st.floats(p_lo * height, p_hi * height)),
        "fx": draw(st.floats(f_lo * width, f_hi * width)),
        "fy": draw(st.floats(f_lo * height, f_hi * height)),
    }


def _sorted_pair(
    low: float, high: float, gap: float = 1e-3
) -> st.SearchStrategy[tuple[float, float]]:
    return st.tuples(st.floats(low, high - gap), st.floats(gap, high - low)).map(
        lambda t: (t[0], min(t[0] + t[1], high))
    )


def from_specs(cls: type) -> st.SearchStrategy[dict[str, Any]]:
    """A mapping for ``cls`` with every field drawn within its ``spec`` limits."""
    if cls is Intrinsics:
        return _intrinsics()
    hints = typing.get_type_hints(cls)
    parts: dict[str, st.SearchStrategy[Any]] = {}
    for f in dataclasses.fields(cls):
        hint, meta = hints[f.name], dict(f.metadata)
        default = f.default if f.default is not dataclasses.MISSING else None
        if dataclasses.is_dataclass(hint):
            parts[f.name] = from_specs(typing.cast(type, hint))
        elif "choices" in meta:
            parts[f.name] = st.sampled_from(meta["choices"])
        elif hint is bool:
            parts[f.name] = st.booleans()
        elif hint in (int, float):
            parts[f.name] = _number(meta, float(default), integer=hint is int)
        elif hint is str:
            parts[f.name] = st.just(default)  # the model: the planner never loads one
        elif typing.get_origin(hint) is tuple:
            parts[f.name] = st.just(default)  # drawn with their cross-field rules below
        else:  # pragma: no cover - a new field type: teach this strategy
            raise AssertionError(f"{cls.__name__}.{f.name}: no strategy for {hint}")
    return st.fixed_dictionaries(parts)


@st.composite
def configs(draw: st.DrawFn, only: tuple[str, ...] | None = None) -> VinenavConfig:
    """Any valid configuration; with ``only``, the other sections keep their defaults."""
    tree = draw(from_specs(VinenavConfig))
    if only is not None:
        base = to_mapping(VinenavConfig())
        tree = {k: (v if k in only else base[k]) for k, v in tree.items()}
    lane = dict(tree["lane"])  # (a copy: the defaults' mapping is shared)
    lane["min_range_m"], lane["max_range_m"] = draw(_sorted_pair(0.05, 20.0))
    lane["min_height_m"], lane["max_height_m"] = draw(_sorted_pair(0.0, 5.0))
    if only is None or "lane" in only:
        tree["lane"] = lane
    if only is None or "row_end" in only:
        row_end = dict(tree["row_end"])
        row_end["min_range_m"], row_end["max_range_m"] = draw(_sorted_pair(0.05, 20.0))
        row_end["max_wall_start_m"] = draw(st.floats(row_end["min_range_m"] + 1e-3, 20.0))
        row_end["min_height_m"], row_end["max_height_m"] = draw(_sorted_pair(0.0, 5.0))
        row_end["trigger_m"], row_end["release_m"] = draw(
            _sorted_pair(1e-3, row_end["max_range_m"], min(1e-3, row_end["max_range_m"] / 4))
        )
        tree["row_end"] = row_end
    if only is None or "camera" in only:
        estimate = dict(tree["camera"]["mount_estimate"])
        estimate["min_range_m"], estimate["max_range_m"] = draw(_sorted_pair(0.05, 10.0))
        tree["camera"] = {**tree["camera"], "mount_estimate": estimate}
    if only is None or "obstacle" in only:
        tree["obstacle"] = {
            **tree["obstacle"],
            "roi_x": draw(_sorted_pair(0.0, 1.0, 0.01)),
            "roi_y": draw(_sorted_pair(0.0, 1.0, 0.01)),
        }
    control = tree["control"]
    tree["cnn"] = {
        **tree["cnn"],
        **{
            name: (
                draw(st.floats(0.0, 1.0)) * control["max_linear_m_s"],
                draw(st.floats(-1.0, 1.0)) * control["max_angular_rad_s"],
            )
            for name in CNN_COMMANDS
        },
    }
    try:
        return from_mapping(VinenavConfig, tree)
    except ConfigError as exc:  # the strategy must only draw valid configurations
        raise AssertionError(f"drew an invalid configuration: {exc}") from exc


# -- inputs, garbage included -----------------------------------------------------------

DTYPES = [np.uint16, np.float32, np.float64, np.int32, np.uint8, np.bool_, np.float16]


def _arrays(dtype: Any, ndim: st.SearchStrategy[int]) -> st.SearchStrategy[np.ndarray]:
    return ndim.flatmap(
        lambda n: hnp.arrays(dtype, hnp.array_shapes(min_dims=n, max_dims=n, max_side=SIDE))
    )


def depth_frames() -> st.SearchStrategy[object]:
    plausible = st.tuples(st.integers(16, SIDE), st.integers(16, SIDE)).flatmap(
        lambda hw: hnp.arrays(np.uint16, hw, elements=st.integers(0, 9000))
    )
    metres = st.tuples(st.integers(16, SIDE), st.integers(16, SIDE)).flatmap(
        lambda hw: hnp.arrays(np.float32, hw, elements=st.floats(width=32))  # nan, inf too
    )
    garbage = st.sampled_from(DTYPES).flatmap(lambda d: _arrays(d, st.integers(0, 4)))
    others = st.sampled_from([None, "depth", 3, [[1, 2], [3, 4]], b"\x00" * 8])
    return st.one_of(plausible, plausible, metres, garbage, others)


def rgb_frames(depth: object) -> st.SearchStrategy[object]:
    shape = getattr(depth, "shape", (16, 16))[:2]
    matching = (
        hnp.arrays(np.uint8, (*shape, 3)) if len(shape) == 2 and min(shape) > 0 else st.nothing()
    )
    garbage = st.sampled_from([np.uint8, np.float32]).flatmap(
        lambda d: _arrays(d, st.integers(0, 4))
    )
    return st.one_of(st.none(), matching, matching, garbage, st.just("rgb"))


@dataclasses.dataclass
class RosTime:
    sec: int
    nanosec: int


STAMPS = st.one_of(
    st.none(),
    st.floats(),  # nan, +-inf, huge
    st.integers(-(10**30), 10**30),
    st.builds(RosTime, st.integers(-(2**31), 2**31), st.integers(0, 10**9)),
    st.builds(np.datetime64, st.integers(-(10**12), 10**12), st.just("ms")),
    st.text(max_size=8),
    st.sampled_from([1j, object(), np.array([1.0, 2.0]), np.float32(3.0), True]),
)


class Drawn:
    """The CNN backup as a test double: whatever probabilities hypothesis draws."""

    labels = LABELS

    def __init__(self, outputs: list[Any]) -> None:
        self.outputs = outputs

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        out = self.outputs.pop(0) if self.outputs else [0.0, 1.0, 0.0]
        return np.asarray(out)


PROBABILITIES = st.one_of(
    st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3),
    st.lists(st.floats(), min_size=0, max_size=5),  # garbage: nan, inf, wrong length
)


def within_limits(cmd: Command, cfg: VinenavConfig) -> None:
    assert isinstance(cmd, Command)
    assert math.isfinite(cmd.linear_m_s) and math.isfinite(cmd.angular_rad_s), cmd
    assert 0.0 <= cmd.linear_m_s <= cfg.control.max_linear_m_s, cmd
    assert abs(cmd.angular_rad_s) <= cfg.control.max_angular_rad_s, cmd
    assert isinstance(cmd.reason, str) and cmd.reason


# -- the properties ---------------------------------------------------------------------


@FAST
@given(configs())
def test_every_drawn_configuration_is_valid(cfg: VinenavConfig) -> None:
    assert isinstance(cfg, VinenavConfig)
    for name in CNN_COMMANDS:
        linear, angular = getattr(cfg.cnn, name)
        assert 0.0 <= linear <= cfg.control.max_linear_m_s
        assert abs(angular) <= cfg.control.max_angular_rad_s


@FAST
@given(st.data(), configs(), st.lists(PROBABILITIES, max_size=4))
def test_step_never_raises_and_stays_within_the_limits(
    data: st.DataObject, cfg: VinenavConfig, outputs: list[Any]
) -> None:
    planner = Planner(cfg, Drawn(outputs))
    for _ in range(3):  # a short stream: shaping and the frozen check carry state
        depth = data.draw(depth_frames(), "depth")
        rgb = data.draw(rgb_frames(depth), "rgb")
        stamp = data.draw(STAMPS, "stamp")
        within_limits(planner.step(depth, rgb, stamp), cfg)  # type: ignore[arg-type]


@FAST
@given(st.data(), configs())
def test_plan_raises_only_frame_errors(data: st.DataObject, cfg: VinenavConfig) -> None:
    planner = Planner(cfg, Drawn([]))
    depth = data.draw(depth_frames(), "depth")
    rgb = data.draw(rgb_frames(depth), "rgb")
    stamp = data.draw(STAMPS, "stamp")
    try:
        cmd = planner.plan(depth, rgb, stamp)  # type: ignore[arg-type]
    except FrameError:
        return
    within_limits(cmd, cfg)


#: Which layer decided, over the lane property's examples (checked by the test after it).
SOURCES: collections.Counter[Source] = collections.Counter()


@FAST
@given(
    st.one_of(configs(), configs(only=("control", "lane", "cnn", "planner"))),
    st.integers(0, 2**32 - 1),
)
def test_a_lane_drives_within_the_limits_for_any_configuration(
    cfg: VinenavConfig, seed: int
) -> None:
    # Structured frames reach the depth path (window, lane term, shaping) and the CNN, not only
    # stops: a row end anywhere across the frame, a live colour stream, room for the frame.
    cfg = dataclasses.replace(
        cfg,
        planner=dataclasses.replace(cfg.planner, max_frame_pixels=DEFAULT_MAX_FRAME_PIXELS),
    )
    rng = np.random.default_rng(seed)
    planner = Planner(cfg, Drawn([[0.1, 0.8, 0.1]] * 3))
    for i in range(3):
        x = int(rng.integers(0, 120))
        depth = corridor_frame((120, 160), [(x, 40, 40, 30)])
        depth += rng.integers(0, 3, depth.shape).astype(np.uint16)
        rgb = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
        cmd = planner.step(depth, rgb, 0.1 * i)
        within_limits(cmd, cfg)
        SOURCES[cmd.source] += 1


def test_the_lane_property_reached_the_driving_layers() -> None:
    # Not a vacuous property: drawn configurations do drive (with the default ones: depth).
    if not SOURCES:  # run on its own (-k): run the property first
        test_a_lane_drives_within_the_limits_for_any_configuration()
    assert SOURCES[Source.DEPTH] > 0 and SOURCES[Source.CNN] > 0, SOURCES


@settings(max_examples=5, deadline=None)
@given(st.data())
@pytest.mark.parametrize("cls", [CnnControlConfig, LaneConfig, ObstacleConfig])
def test_the_spec_strategy_covers_every_field(cls: type, data: st.DataObject) -> None:
    # A new field without a strategy fails here rather than silently being left out.
    names = {f.name for f in dataclasses.fields(cls)}
    assert set(data.draw(from_specs(cls))) == names


class DrawnHeading(Drawn):
    """A heading model as a test double: drawn probabilities and drawn bearings (any float)."""

    def __init__(self, outputs: list[Any], bearings: list[float]) -> None:
        super().__init__(outputs)
        self.bearings = bearings

    def infer(self, rgb: np.ndarray) -> Any:
        from vinenav.core.types import Prediction

        bearing = self.bearings.pop(0) if self.bearings else 0.0
        return Prediction.of(self.predict(rgb), bearing)


@FAST
@given(
    configs(only=("control", "lane", "cnn", "planner")),
    st.lists(st.floats(), min_size=1, max_size=8),  # bearings: nan, inf, huge included
    st.lists(st.tuples(st.booleans(), st.floats(0.0, 2.0)), min_size=1, max_size=8),
    st.integers(0, 2**32 - 1),
)
def test_the_backup_with_a_heading_drives_within_the_limits(
    cfg: VinenavConfig,
    bearings: list[float],
    frames: list[tuple[bool, float]],
    seed: int,
) -> None:
    # Depth frames (the lane memory is set) and blind ones (the backup steers on the drawn
    # bearing, the memory and the decay) in any order, at any frame interval.
    cfg = dataclasses.replace(
        cfg,
        planner=dataclasses.replace(cfg.planner, max_frame_pixels=DEFAULT_MAX_FRAME_PIXELS),
    )
    rng = np.random.default_rng(seed)
    planner = Planner(cfg, DrawnHeading([[0.05, 0.9, 0.05]] * len(frames), bearings))
    stamp = 0.0
    for blind, dt in frames:
        stamp += dt
        x = int(rng.integers(0, 120))
        depth = corridor_frame((120, 160), [(x, 40, 40, 30)])
        if blind:
            depth[:] = 0
        rgb = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
        cmd = planner.step(depth, rgb, stamp)
        within_limits(cmd, cfg)  # the backup's own limit comes before the shaper's smoothing
