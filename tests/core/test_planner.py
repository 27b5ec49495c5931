"""The dual-layer planner: obstacle -> depth window -> classifier -> stop, and fail-safe."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vinenav.core.frames import FrameError
from vinenav.core.planner import Planner, bounded
from vinenav.core.settings import ControlConfig, LaneConfig, PlannerConfig, VinenavConfig
from vinenav.core.types import LABELS, Command, HeadingClassifier, Prediction, Source
from vinenav.synthetic.scenes import corridor_frame

SHAPE = (480, 640)
RGB = np.zeros((*SHAPE, 3), np.uint8)
WINDOW = corridor_frame(SHAPE, [(400, 200, 80, 80)])  # d = +120 px
BLANK = np.zeros(SHAPE, np.uint16)  # no valid depth: the depth layer gives up


class FixedClassifier:
    """Test double for the CNN: fixed probabilities, counts its calls."""

    labels = LABELS

    def __init__(self, probs: list[float] | Exception) -> None:
        self.probs = probs
        self.calls = 0

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        self.calls += 1
        if isinstance(self.probs, Exception):
            raise self.probs
        return np.asarray(self.probs)


def config(mode: str = "dual", lane_gain: float = 0.0, **control: float) -> VinenavConfig:
    """The planner config; lane centring off unless asked (these tests check the paper's law)."""
    base = VinenavConfig()
    return dataclasses.replace(
        base,
        planner=PlannerConfig(mode=mode),
        control=dataclasses.replace(base.control, **control),
        lane=LaneConfig(gain_rad_s_per_m=lane_gain),
    )


def test_depth_window_drives_with_the_control_law() -> None:
    clf = FixedClassifier([0.1, 0.8, 0.1])
    cmd = Planner(config(), clf).plan(WINDOW, RGB)
    assert cmd.source is Source.DEPTH
    assert cmd.reason == "window found"
    assert cmd.d_px == 120.0
    assert cmd.window is not None and cmd.window.x == 400
    # (120 / 320)^2 = 0.140625
    assert (cmd.linear_m_s, cmd.angular_rad_s) == pytest.approx((0.859375, -0.140625))
    assert cmd.probabilities is None and clf.calls == 0
    assert cmd.elapsed_s > 0


def test_obstacle_overrides_everything() -> None:
    depth = WINDOW.copy()
    depth[150:250, 250:350] = 500  # 10000 px at 0.5 m in the central ROI
    cmd = Planner(config()).plan(depth, RGB)
    assert cmd.is_stop and cmd.source is Source.OBSTACLE and cmd.reason == "obstacle"


def test_no_window_falls_back_to_a_confident_classifier() -> None:
    cmd = Planner(config(), FixedClassifier([0.9, 0.05, 0.05])).plan(BLANK, RGB)
    assert cmd.source is Source.CNN
    assert cmd.reason == "no valid depth; cnn left 0.90"
    assert (cmd.linear_m_s, cmd.angular_rad_s) == (0.3, -0.5)  # camera at the left side
    assert cmd.probabilities == (0.9, 0.05, 0.05)


def test_unconfident_classifier_stops() -> None:
    cmd = Planner(config(), FixedClassifier([0.25, 0.5, 0.25])).plan(BLANK, RGB)
    assert cmd.is_stop and cmd.source is Source.STOP
    assert cmd.reason == "no valid depth; cnn center 0.50 below 0.60"
    assert cmd.probabilities == (0.25, 0.5, 0.25)


def test_no_classifier_stops_with_the_depth_reason() -> None:
    cmd = Planner(config()).plan(np.full(SHAPE, 5000, np.uint16), RGB)
    assert cmd.is_stop and (cmd.source, cmd.reason) == (Source.STOP, "window too large")


def test_depth_mode_never_asks_the_classifier() -> None:
    clf = FixedClassifier([0.0, 1.0, 0.0])
    cmd = Planner(config("depth"), clf).plan(BLANK, RGB)
    assert cmd.is_stop and cmd.reason == "no valid depth" and clf.calls == 0


def test_cnn_mode_ignores_the_window() -> None:
    cmd = Planner(config("cnn"), FixedClassifier([0.1, 0.1, 0.8])).plan(WINDOW, RGB)
    assert cmd.source is Source.CNN and cmd.reason == "depth layer off; cnn right 0.80"
    assert (cmd.linear_m_s, cmd.angular_rad_s) == (0.3, 0.5)


def test_cnn_mode_without_classifier() -> None:
    cmd = Planner(config("cnn")).plan(WINDOW, RGB)
    assert cmd.is_stop and cmd.reason == "no classifier"


def test_missing_rgb_for_the_classifier() -> None:
    cmd = Planner(config(), FixedClassifier([0.0, 1.0, 0.0])).plan(BLANK, None)
    assert cmd.is_stop and cmd.reason == "no valid depth; no RGB frame for the classifier"


def test_invalid_classifier_output_stops() -> None:
    cmd = Planner(config(), FixedClassifier([np.nan, 0.5, 0.5])).plan(BLANK, RGB)
    assert (
        cmd.is_stop and cmd.reason == "no valid depth; classifier output invalid: [nan, 0.5, 0.5]"
    )


def test_classifier_with_other_labels_is_refused() -> None:
    clf = FixedClassifier([0.0, 1.0, 0.0])
    clf.labels = ("a", "b", "c")  # type: ignore[assignment]
    with pytest.raises(ValueError, match=r"classifier labels \('a', 'b', 'c'\) differ"):
        Planner(config(), clf)


@pytest.mark.parametrize(
    ("depth", "rgb", "message"),
    [
        (
            WINDOW.astype(np.int32),
            RGB,
            "depth frame must be uint16 millimetres or float metres, got int32",
        ),
        (
            np.zeros((480, 640, 3), np.uint16),
            RGB,
            r"depth frame must be H x W, got shape \(480, 640, 3\)",
        ),
        (np.zeros((1, 640), np.uint16), None, "depth frame is too small: 1 x 640"),
        ([[1, 2], [3, 4]], None, "depth frame must be a numpy array, got list"),
        (
            WINDOW,
            np.zeros((240, 320, 3), np.uint8),
            r"RGB frame \(240 x 320\) and depth frame \(480 x 640\) differ in size",
        ),
        (WINDOW, RGB.astype(np.float32), "RGB frame must be uint8, got float32"),
        (WINDOW, RGB[:, :, 0], r"RGB frame must be H x W x 3, got shape \(480, 640\)"),
    ],
)
def test_bad_frames_raise_at_the_api_and_stop_in_the_loop(
    depth: object, rgb: object, message: str
) -> None:
    planner = Planner(config())
    with pytest.raises(FrameError, match=message):
        planner.plan(depth, rgb)  # type: ignore[arg-type]
    cmd = planner.step(depth, rgb)  # type: ignore[arg-type]
    assert cmd.is_stop and cmd.source is Source.STOP
    assert cmd.reason.startswith("bad frame: ")


def test_float_metres_equal_uint16_millimetres() -> None:
    metres = WINDOW.astype(np.float32) / 1000.0
    metres[0, 0] = np.inf  # no reading
    a = Planner(config()).plan(metres, RGB)
    b = Planner(config()).plan(WINDOW, RGB)
    assert (a.d_px, a.linear_m_s, a.angular_rad_s) == (b.d_px, b.linear_m_s, b.angular_rad_s)


@pytest.mark.parametrize("bad", [np.nan, -1.0, -np.inf, 0.0, 9.0])
def test_nan_negative_and_beyond_range_metres_are_no_reading(bad: float) -> None:
    # Since the one depth policy (core.frames): these readings are 0 mm, not a bad frame.
    metres = WINDOW.astype(np.float32) / 1000.0
    millimetres = WINDOW.copy()
    metres[:, :100] = bad
    millimetres[:, :100] = 0
    a = Planner(config()).plan(metres, RGB)
    b = Planner(config()).plan(millimetres, RGB)
    assert (a.d_px, a.linear_m_s, a.angular_rad_s, a.reason) == (
        b.d_px,
        b.linear_m_s,
        b.angular_rad_s,
        b.reason,
    )
    assert a.source is Source.DEPTH


def test_exception_inside_becomes_a_stop() -> None:
    planner = Planner(config(), FixedClassifier(RuntimeError("boom")))
    cmd = planner.step(BLANK, RGB)
    assert cmd.is_stop and cmd.reason == "planner error: RuntimeError: boom"
    with pytest.raises(RuntimeError, match="boom"):
        planner.plan(BLANK, RGB)


def test_smoothing_uses_the_previous_command() -> None:
    planner = Planner(config(smoothing_alpha=0.5))
    centred = corridor_frame(SHAPE, [(280, 220, 80, 60)])  # d = 0: (1.0, 0.0)
    first = planner.step(centred, RGB, stamp_s=0.0)
    assert (first.linear_m_s, first.angular_rad_s) == (1.0, 0.0)
    second = planner.step(WINDOW, RGB, stamp_s=0.1)
    # 0.5 * (0.859375, -0.140625) + 0.5 * (1, 0)
    assert (second.linear_m_s, second.angular_rad_s) == pytest.approx((0.9296875, -0.0703125))


def test_acceleration_limit_ramps_up_after_a_stop() -> None:
    planner = Planner(config(max_linear_accel_m_s2=0.5, max_angular_accel_rad_s2=1.0))
    centred = corridor_frame(SHAPE, [(280, 220, 80, 60)])
    assert planner.step(BLANK, RGB, stamp_s=10.0).is_stop  # stop: the shaper restarts at 0
    cmd = planner.step(centred, RGB, stamp_s=10.2)
    assert cmd.linear_m_s == pytest.approx(0.1)  # 0.5 m/s^2 * 0.2 s
    cmd = planner.step(centred, RGB, stamp_s=10.6)
    assert cmd.linear_m_s == pytest.approx(0.3)
    planner.reset()  # forget: the next command is taken as it is
    assert planner.step(centred, RGB, stamp_s=11.0).linear_m_s == 1.0


def test_stops_are_never_shaped() -> None:
    planner = Planner(config(smoothing_alpha=0.1))
    planner.step(corridor_frame(SHAPE, [(280, 220, 80, 60)]), RGB, stamp_s=0.0)
    obstacle = WINDOW.copy()
    obstacle[150:250, 250:350] = 500
    cmd = planner.step(obstacle, RGB, stamp_s=0.1)
    assert (cmd.linear_m_s, cmd.angular_rad_s) == (0.0, 0.0)


def test_faithful_defaults() -> None:
    assert ControlConfig().smoothing_alpha == 1.0
    assert ControlConfig().max_linear_accel_m_s2 == 0.0
    assert Planner(VinenavConfig()).mode == "dual"


# -- the reliability review's failing cases (issue 14) -----------------------------------


@dataclasses.dataclass
class RosTime:  # builtin_interfaces/Time: what msg.header.stamp is
    sec: int
    nanosec: int


@pytest.mark.parametrize(
    ("stamp", "seconds"),
    [
        (RosTime(sec=5, nanosec=500_000_000), 5.5),
        (np.datetime64(7, "s"), 7.0),
        (np.float64(8.25), 8.25),
        ("12.5", 12.5),
    ],
)
def test_stamps_of_every_kind_drive(stamp: object, seconds: float) -> None:
    # finding 4: a ROS header stamp or np.datetime64 made step() raise TypeError
    planner = Planner(config(max_linear_accel_m_s2=1.0))
    assert planner.step(BLANK, RGB, stamp_s=seconds - 0.25).is_stop  # the shaper starts at 0
    cmd = planner.step(WINDOW, RGB, stamp_s=stamp)
    assert cmd.source is Source.DEPTH
    assert cmd.linear_m_s == pytest.approx(0.25)  # 1 m/s^2 over the 0.25 s between the stamps


@pytest.mark.parametrize(
    ("stamp", "message"),
    [
        ("abc", "stamp 'abc' is not a time in seconds"),
        (np.array([1, 2]), r"stamp array\(\[1, 2\]\) is not a time in seconds"),
        (1j, "stamp 1j is not a time in seconds"),
        (np.nan, "stamp nan is not a finite time"),
        (np.datetime64("NaT"), "is not a time in seconds"),
    ],
)
def test_a_stamp_that_is_no_time_is_a_frame_error_and_a_stop(stamp: object, message: str) -> None:
    planner = Planner(config())
    with pytest.raises(FrameError, match=message):
        planner.plan(WINDOW, RGB, stamp_s=stamp)
    cmd = planner.step(WINDOW, RGB, stamp_s=stamp)
    assert cmd.is_stop and cmd.source is Source.STOP
    assert cmd.reason.startswith("bad frame: stamp ")


def test_step_with_an_unprintable_stamp_never_raises() -> None:
    class Hostile:
        def __getattr__(self, name: str) -> object:
            raise RuntimeError("no attributes here")

        def __repr__(self) -> str:
            raise RuntimeError("no repr either")

    cmd = Planner(config()).step(WINDOW, RGB, stamp_s=Hostile())
    assert cmd.is_stop and cmd.reason == "bad frame: stamp <Hostile> is not a time in seconds"


@pytest.mark.filterwarnings("ignore:the matrix subclass:PendingDeprecationWarning")
def test_an_ndarray_subclass_is_read_as_an_array() -> None:
    # np.matrix made plan() raise ValueError ("object too deep") instead of FrameError
    cmd = Planner(config()).plan(np.asmatrix(WINDOW), RGB)
    assert cmd.source is Source.DEPTH and cmd.d_px == 120.0


@pytest.mark.parametrize(
    ("shape", "message"),
    [
        ((20000, 2), "depth frame is too small: 20000 x 2 (each side needs at least 16 px)"),
        ((2, 20000), "depth frame is too small: 2 x 20000 (each side needs at least 16 px)"),
        ((8, 8), "depth frame is too small: 8 x 8 (each side needs at least 16 px)"),
        (
            (16, 200),
            "depth frame 16 x 200 is too narrow: the longer side is more than 4 times the shorter",
        ),
        (
            (10000, 10000),
            "depth frame is too large: 10000 x 10000 = 100000000 pixels, above "
            "planner.max_frame_pixels (12582912)",
        ),
    ],
)
def test_degenerate_and_huge_frames_stop_at_once(shape: tuple[int, int], message: str) -> None:
    # findings 10 and 12: 20000 x 2 drove at 0.64 m/s; 10000 x 10000 took 14 s and 2.6 GB.
    # The frames are broadcast views (7 m everywhere): reading the huge one's pixels would show
    # in the time.
    depth = np.broadcast_to(np.uint16(7000), shape)
    cmd = Planner(config()).step(depth, None)
    assert cmd.is_stop and cmd.reason == f"bad frame: {message}"
    assert cmd.elapsed_s < 0.05


def test_tiny_random_frames_never_drive() -> None:
    # finding 12: random 2-12 px frames sometimes gave "window found"
    rng = np.random.default_rng(0)
    planner = Planner(config())
    for _ in range(200):
        h, w = rng.integers(1, 16, 2)
        cmd = planner.step(rng.integers(0, 9000, (h, w)).astype(np.uint16), None)
        assert cmd.is_stop and cmd.reason.startswith("bad frame: depth frame is too small")


def test_the_frame_size_limit_is_a_setting() -> None:
    small = dataclasses.replace(
        config(), planner=dataclasses.replace(config().planner, max_frame_pixels=320 * 240)
    )
    cmd = Planner(small).step(WINDOW, RGB)
    assert cmd.reason == (
        "bad frame: depth frame is too large: 480 x 640 = 307200 pixels, above "
        "planner.max_frame_pixels (76800)"
    )
    assert Planner(config()).step(WINDOW, RGB).source is Source.DEPTH


def test_a_command_beyond_the_limits_is_clamped_whatever_bypassed_the_checks() -> None:
    # finding 2: (100, 0), (-2, 0), (0.5, 50) went out as they were. The settings now refuse
    # them; the last clamp holds even if a setting got past (here forced into the frozen config).
    for centre, expected in (((100.0, 0.0), (1.0, 0.0)), ((-2.0, 0.0), (0.0, 0.0))):
        cfg = config()
        object.__setattr__(cfg.cnn, "center", centre)
        cmd = Planner(cfg, FixedClassifier([0.0, 1.0, 0.0])).plan(BLANK, RGB)
        assert (cmd.linear_m_s, cmd.angular_rad_s) == expected
        if expected != (0.0, 0.0):
            assert cmd.reason == "no valid depth; cnn center 1.00; clamped to the control limits"
    cfg = config()
    object.__setattr__(cfg.cnn, "center", (0.5, 50.0))
    cmd = Planner(cfg, FixedClassifier([0.0, 1.0, 0.0])).plan(BLANK, RGB)
    assert (cmd.linear_m_s, cmd.angular_rad_s) == (0.5, 1.0)
    object.__setattr__(cfg.cnn, "center", (0.5, -50.0))
    cmd = Planner(cfg, FixedClassifier([0.0, 1.0, 0.0])).plan(BLANK, RGB)
    assert (cmd.linear_m_s, cmd.angular_rad_s) == (0.5, -1.0)
    assert cmd.source is Source.CNN


def test_the_clamp_leaves_commands_within_the_limits_alone() -> None:
    cmd = Command(0.4, -0.2, Source.DEPTH, "window found")
    assert bounded(cmd, ControlConfig()) is cmd
    over = bounded(Command(1.0 + 1e-12, 0.0, Source.DEPTH, "window found"), ControlConfig())
    assert (over.linear_m_s, over.reason) == (1.0, "window found")  # rounding: not reported


class BearingClassifier(FixedClassifier):
    """A classifier with a heading output: fixed probabilities and row bearing."""

    def __init__(self, probs: list[float], bearing_rad: float | None) -> None:
        super().__init__(probs)
        self.bearing_rad = bearing_rad

    def infer(self, rgb: np.ndarray) -> Prediction:
        return Prediction.of(self.predict(rgb), self.bearing_rad)


def cnn_config(controller: str = "proportional", **cnn: object) -> VinenavConfig:
    base = config("cnn")
    return dataclasses.replace(
        base, cnn=dataclasses.replace(base.cnn, controller=controller, **cnn)
    )


def test_the_proportional_controller_steers_from_the_bearing() -> None:
    clf = BearingClassifier([0.1, 0.8, 0.1], 0.2)  # the row runs 0.2 rad left of the axis
    assert isinstance(clf, HeadingClassifier)
    cmd = Planner(cnn_config(), clf).plan(BLANK, RGB)
    # Defaults: 1.2 rad/s per rad, 0.4 m/s: turn left by 0.24 rad/s.
    assert (cmd.linear_m_s, cmd.angular_rad_s) == pytest.approx((0.4, 0.24))
    assert cmd.source is Source.CNN
    assert cmd.reason == "depth layer off; cnn center 0.80, row bearing +11.5 deg"
    right = Planner(
        cnn_config(bearing_gain_rad_s_per_rad=2.0), BearingClassifier([0.1, 0.1, 0.8], -0.1)
    )
    assert right.plan(BLANK, RGB).angular_rad_s == pytest.approx(-0.2)


def test_the_proportional_command_is_bounded() -> None:
    # 10 rad/s per rad x 1 rad = 10 rad/s: clamped to the control limit.
    clf = BearingClassifier([0.1, 0.8, 0.1], 1.0)
    cmd = Planner(cnn_config(bearing_gain_rad_s_per_rad=10.0), clf).plan(BLANK, RGB)
    assert cmd.angular_rad_s == VinenavConfig().control.max_angular_rad_s


def test_the_class_controller_stays_selectable_and_is_the_fallback() -> None:
    clf = BearingClassifier([0.1, 0.1, 0.8], 0.3)
    cmd = Planner(cnn_config("classes"), clf).plan(BLANK, RGB)
    assert (cmd.linear_m_s, cmd.angular_rad_s) == (0.3, 0.5)
    assert cmd.reason == "depth layer off; cnn right 0.80"
    # A model without a heading (bearing None) drives the class commands.
    cmd = Planner(cnn_config(), BearingClassifier([0.8, 0.1, 0.1], None)).plan(BLANK, RGB)
    assert (cmd.linear_m_s, cmd.angular_rad_s) == (0.3, -0.5)


def test_low_confidence_or_a_bad_bearing_stops_the_proportional_controller() -> None:
    cmd = Planner(cnn_config(), BearingClassifier([0.3, 0.4, 0.3], 0.1)).plan(BLANK, RGB)
    assert cmd.is_stop and cmd.reason == "depth layer off; cnn center 0.40, row 0.70 below 0.85"
    top = cnn_config(gate="top")
    cmd = Planner(top, BearingClassifier([0.3, 0.4, 0.3], 0.1)).plan(BLANK, RGB)
    assert cmd.is_stop and cmd.reason == "depth layer off; cnn center 0.40 below 0.60"
    cmd = Planner(cnn_config(), BearingClassifier([0.1, 0.8, 0.1], float("nan"))).plan(BLANK, RGB)
    assert cmd.is_stop and cmd.reason == "depth layer off; classifier bearing invalid: nan"


def test_the_controller_setting_is_checked() -> None:
    from vinenav.config import from_mapping
    from vinenav.errors import ConfigError

    with pytest.raises(
        ConfigError, match=r"controller: 'pid' is not one of 'proportional', 'classes'"
    ):
        from_mapping(VinenavConfig, {"cnn": {"controller": "pid"}})


def test_a_view_between_centre_and_a_side_is_a_row_for_the_adjacent_gate() -> None:
    # The bundled model at a start 7.8 deg off in the simulator: [0.39, 0.54, 0.07].
    clf = BearingClassifier([0.39, 0.54, 0.07], -0.12)
    cmd = Planner(cnn_config(), clf).plan(BLANK, RGB)
    assert cmd.source is Source.CNN and cmd.linear_m_s == 0.4
    assert cmd.angular_rad_s == pytest.approx(-1.2 * 0.12)
    assert cmd.reason == "depth layer off; cnn center 0.54, row bearing -6.9 deg"
    # The top gate stops it (0.54 < 0.6); so do the class commands, whatever the gate.
    for cfg in (cnn_config(gate="top"), cnn_config("classes")):
        cmd = Planner(cfg, clf).plan(BLANK, RGB)
        assert cmd.is_stop and cmd.reason == "depth layer off; cnn center 0.54 below 0.60"


def test_the_hold_carries_the_heading_over_frames_that_fail_the_gate() -> None:
    clf = BearingClassifier([0.1, 0.8, 0.1], 0.1)
    # The same blank frames at advancing stamps: the frozen-camera stop off for this test.
    cfg = cnn_config(hold_s=1.0, bearing_filter=1.0)
    cfg = dataclasses.replace(cfg, planner=PlannerConfig(mode="cnn", max_frozen_s=0.0))
    planner = Planner(cfg, clf)
    first = planner.plan(BLANK, RGB, stamp_s=0.0)
    assert first.angular_rad_s == pytest.approx(0.12)  # 1.2 x 0.1, no acceleration limit hit
    clf.probs = [0.2, 0.55, 0.25]  # the row end in view: row 0.80, below 0.85
    held = planner.plan(BLANK, RGB, stamp_s=0.5)
    assert held.source is Source.CNN and held.linear_m_s == first.linear_m_s
    assert held.reason == (
        "depth layer off; cnn center 0.55, row 0.80 below 0.85: holding the carried row "
        f"bearing {math.degrees(0.1 - first.angular_rad_s * 0.5):+.1f} deg (0.5 of 1.0 s)"
    )
    assert planner.plan(BLANK, RGB, stamp_s=1.0).source is Source.CNN  # 1.0 s: still held
    late = planner.plan(BLANK, RGB, stamp_s=1.1)
    assert late.is_stop and late.reason == "depth layer off; cnn center 0.55, row 0.80 below 0.85"
    # Off (0 s): the first frame that fails stops.
    planner = Planner(cnn_config(hold_s=0.0), BearingClassifier([0.1, 0.8, 0.1], 0.1))
    planner.plan(BLANK, RGB, stamp_s=0.0)
    planner.classifier.probs = [0.2, 0.55, 0.25]  # type: ignore[union-attr]
    assert planner.plan(BLANK, RGB, stamp_s=0.1).is_stop


def test_the_obstacle_stop_comes_before_the_hold() -> None:
    clf = BearingClassifier([0.1, 0.8, 0.1], 0.1)
    cfg = cnn_config(hold_s=1.0, bearing_filter=1.0)
    cfg = dataclasses.replace(cfg, planner=PlannerConfig(mode="cnn", max_frozen_s=0.0))
    planner = Planner(cfg, clf)
    planner.plan(BLANK, RGB, stamp_s=0.0)
    clf.probs = [0.2, 0.55, 0.25]  # fails the gate: held from here on
    assert planner.plan(BLANK, RGB, stamp_s=0.25).source is Source.CNN
    obstacle = WINDOW.copy()
    obstacle[150:250, 250:350] = 500  # 10000 px at 0.5 m in the central ROI
    cmd = planner.plan(obstacle, RGB, stamp_s=0.5)
    assert cmd.is_stop and cmd.source is Source.OBSTACLE and cmd.reason == "obstacle"
    # A stop is no row frame: the hold still counts from 0.0 s and ends at 1.0 s.
    assert planner.plan(BLANK, RGB, stamp_s=0.75).source is Source.CNN
    assert planner.plan(BLANK, RGB, stamp_s=1.1).is_stop
