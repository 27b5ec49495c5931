"""The dual-layer planner: obstacle -> depth window -> classifier -> stop, and fail-safe."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vinenav.core.frames import FrameError
from vinenav.core.planner import Planner
from vinenav.core.settings import ControlConfig, LaneConfig, PlannerConfig, VinenavConfig
from vinenav.core.types import LABELS, Source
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
