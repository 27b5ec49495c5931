"""The node logic without middleware: the real planner on synthetic frames."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import H, Raw, W, depth_raw, lane, rgb_raw, row_end_side, solid, tiny_model, wall

from vinenav.core.types import Source
from vinenav.io.images import ImageFields
from vinenav.ros.params import ParamState, param_specs
from vinenav.ros.session import ERROR, OK, WARN, Health, Output, PlannerSession


class Log(list[tuple[str, str]]):
    def __call__(self, level: str, text: str) -> None:
        self.append((level, text))

    def texts(self, level: str) -> list[str]:
        return [t for lv, t in self if lv == level]


def node_params(**params: object) -> ParamState:
    """Every parameter, as a node declares them, with these changed (no model by default)."""
    return ParamState(
        {**{p.name: p.default for p in param_specs()}, "planner.model": "none", **params}
    )


def make(log: Log, **params: object) -> PlannerSession:
    return PlannerSession(node_params(**params), 0.0, log)


def img(raw: Raw, stamp: float) -> ImageFields:
    return ImageFields(
        raw.encoding, raw.height, raw.width, raw.step, raw.data, raw.is_bigendian, stamp
    )


def feed(
    s: PlannerSession, depth: Raw, colour: Raw, stamp: float, now: float = 0.1
) -> Output | None:
    first = s.on_image("depth", img(depth, stamp), now)
    second = s.on_image("color", img(colour, stamp), now)
    return first if second is None else second


def lane_pair(yaw: float, colour_encoding: str = "rgb8") -> tuple[Raw, Raw]:
    depth, rgb = lane(yaw)
    return depth_raw(depth), rgb_raw(rgb, colour_encoding)


@pytest.mark.parametrize("yaw", [15.0, -15.0])
def test_turns_towards_the_row_end(yaw: float) -> None:
    s = make(Log())
    out = feed(s, *lane_pair(yaw), stamp=1.0)
    assert out is not None and out.stamp_s == 1.0
    cmd = out.command
    assert cmd.source is Source.DEPTH
    # row end right of the centre (d > 0) -> turn right (angular < 0), and vice versa
    side = row_end_side(yaw)
    assert np.sign(cmd.d_px) == side
    assert np.sign(cmd.angular_rad_s) == -side
    assert 0.0 < cmd.linear_m_s < 1.0


def test_bgr8_gives_the_same_command_as_rgb8() -> None:
    a = feed(make(Log()), *lane_pair(10.0, "rgb8"), stamp=1.0)
    b = feed(make(Log()), *lane_pair(10.0, "bgr8"), stamp=1.0)
    assert a is not None and b is not None
    assert (a.command.linear_m_s, a.command.angular_rad_s) == (
        b.command.linear_m_s,
        b.command.angular_rad_s,
    )


def test_obstacle_stops() -> None:
    depth, rgb = wall()
    out = feed(make(Log()), depth_raw(depth), rgb_raw(rgb), stamp=1.0)
    assert out is not None
    assert out.command.source is Source.OBSTACLE and out.command.is_stop


def test_depth_stream_waits_for_its_pair() -> None:
    s = make(Log())
    d, _ = lane_pair(0.0)
    assert s.on_image("depth", img(d, 1.0), 0.1) is None


def check_fault(out: Output | None, log: Log, pattern: str) -> None:
    assert out is not None
    assert out.command.is_stop and out.command.source is Source.STOP
    assert pytest.approx(0.0) == out.command.linear_m_s
    import re

    assert re.search(pattern, out.command.reason), out.command.reason
    assert any(re.search(pattern, t) and t.endswith("zero velocity") for t in log.texts("warn")), (
        log
    )


def test_wrong_depth_encoding() -> None:
    log = Log()
    d, _ = lane_pair(0.0)
    bad = Raw("8UC1", d.height, d.width, d.width, d.data[: d.width * d.height])
    out = make(log).on_image("depth", img(bad, 1.0), 0.1)
    check_fault(out, log, r"depth image: encoding '8UC1' is not supported")
    assert out is not None and out.stamp_s == 1.0


def test_wrong_colour_encoding() -> None:
    log = Log()
    _, c = lane_pair(0.0)
    bad = Raw("yuv422", c.height, c.width, c.width * 4, c.data + bytes(c.width * c.height))
    out = make(log).on_image("color", img(bad, 1.0), 0.1)
    check_fault(out, log, r"colour image: encoding 'yuv422' is not supported")


def test_wrong_step() -> None:
    log = Log()
    d, _ = lane_pair(0.0)
    bad = Raw(d.encoding, d.height, d.width, d.width, d.data)  # step in pixels, not bytes
    out = make(log).on_image("depth", img(bad, 1.0), 0.1)
    check_fault(out, log, rf"depth image: step {W} is less than width {W} x 2 bytes = {2 * W}")


def test_wrong_size() -> None:
    log = Log()
    _, c = lane_pair(0.0)
    bad = Raw(c.encoding, c.height, c.width, c.step, c.data[:-30])
    out = make(log).on_image("color", img(bad, 1.0), 0.1)
    n = W * 3 * H
    check_fault(
        out, log, rf"colour image: {n - 30} bytes of data, expected step {W * 3} x height {H} = {n}"
    )


def test_depth_and_colour_of_different_sizes() -> None:
    log = Log()
    d, _ = lane_pair(0.0)
    small = rgb_raw(np.zeros((H // 2, W // 2, 3), np.uint8))
    out = feed(make(log), d, small, stamp=1.0)
    check_fault(
        out,
        log,
        rf"bad frame: RGB frame \({H // 2} x {W // 2}\) and depth frame \({H} x {W}\) differ",
    )


def test_frames_out_of_order() -> None:
    log = Log()
    s = make(log)
    d, c = lane_pair(0.0)
    assert feed(s, d, c, stamp=2.0) is not None
    out = s.on_image("depth", img(d, 1.9), 0.2)
    check_fault(
        out, log, r"depth frame out of order: stamp 1.900000 s is not after the previous 2.000000 s"
    )
    # the next frames in order drive again
    good = feed(s, d, c, stamp=2.1)
    assert good is not None and good.command.source is Source.DEPTH


def test_faults_are_logged_at_most_once_a_second() -> None:
    log = Log()
    s = make(log)
    d, _ = lane_pair(0.0)
    bad = Raw("8UC1", d.height, d.width, d.width, d.data[: d.width * d.height])
    outs = [s.on_image("depth", img(bad, 1.0 + i / 10), 0.1) for i in range(5)]
    assert all(o is not None and o.command.is_stop for o in outs)  # every frame stops...
    assert len(log.texts("warn")) == 1  # ...but the log is not flooded


def test_watchdog_stops_a_camera_that_stops_and_recovers() -> None:
    log = Log()
    s = make(log)
    d, c = lane_pair(0.0)
    assert s.tick(0.3) is None  # starting up
    feed(s, d, c, stamp=1.0, now=0.4)
    assert s.tick(0.8) is None  # 0.4 s old: fresh
    out = s.tick(1.0)  # 0.6 s old
    assert out is not None and out.command.is_stop and out.stamp_s is None
    assert out.command.reason == "watchdog: newest depth frame is 0.60 s old (timeout 0.50 s)"
    assert log.texts("warn") == [out.command.reason]
    again = s.tick(1.1)
    assert again is not None and again.command.is_stop  # keeps stopping, logged once
    assert len(log.texts("warn")) == 1
    back = feed(s, d, c, stamp=1.1, now=1.2)
    assert back is not None and back.command.source is Source.DEPTH
    assert "frames are back" in log.texts("info")
    assert s.tick(1.3) is None


def test_missing_model_stops_with_the_reason(tmp_path: Path) -> None:
    log = Log()
    missing = tmp_path / "gone.onnx"
    s = make(log, **{"planner.model": str(missing)})
    assert s.model_error is not None
    out = feed(s, *lane_pair(15.0), stamp=1.0)
    assert out is not None and out.command.is_stop
    assert out.command.reason.startswith(f"model '{missing}' unavailable: ")
    assert str(missing) in out.command.reason
    assert any("the robot stays stopped" in t for t in log.texts("error"))
    assert s.health(1.0).level == ERROR
    # depth-only mode never asks the CNN, so it drives without the model
    s.reconfigure(ParamState({"planner.model": str(missing), "planner.mode": "depth"}).config)
    assert s.model_error is None
    out = feed(s, *lane_pair(15.0), stamp=1.1)
    assert out is not None and out.command.source is Source.DEPTH


def test_started_with_a_bad_config_stays_stopped() -> None:
    log = Log()
    s = make(log, **{"control.max_linear_m_s": 9.0})
    out = feed(s, *lane_pair(0.0), stamp=1.0)
    assert out is not None and out.command.is_stop
    assert out.command.reason == "control.max_linear_m_s: 9.0 is above the maximum 2.0"
    assert s.health(1.0).level == ERROR


def test_reconfigure_takes_effect() -> None:
    s = make(Log())
    first = feed(s, *lane_pair(0.0), stamp=1.0)
    s.reconfigure(ParamState({"planner.model": "none", "control.max_linear_m_s": 0.5}).config)
    second = feed(s, *lane_pair(0.0), stamp=1.1)
    assert first is not None and second is not None
    # v = v_max * (1 - d^2 / (w/2)^2): the same frame at half v_max gives half the speed
    assert second.command.linear_m_s == pytest.approx(first.command.linear_m_s / 2)


def test_debug_image_when_enabled() -> None:
    d, c = lane_pair(15.0)
    out = feed(make(Log(), **{"ros.publish_debug_image": True}), d, c, stamp=1.0)
    assert out is not None and out.debug_rgb is not None
    assert out.debug_rgb.shape == (H, W, 3)
    _, rgb = lane(15.0)
    assert (out.debug_rgb != rgb).any()  # something was drawn
    plain = feed(make(Log()), d, c, stamp=1.0)
    assert plain is not None and plain.debug_rgb is None


def test_health_levels() -> None:
    s = make(Log())
    assert s.health(0.0).level == OK
    assert s.health(0.0).message == "waiting for frames"
    feed(s, *lane_pair(0.0), stamp=1.0)
    h = s.health(1.0)
    assert (h.level, h.message) == (OK, "running (depth)")
    assert dict(h.values)["pairs"] == "1"
    d, _ = lane_pair(0.0)
    s.on_image("depth", img(Raw("8UC1", 1, 1, 1, b"\x00"), 2.0), 1.1)
    assert s.health(1.2).level == WARN


def test_shutdown_stop() -> None:
    log = Log()
    out = make(log).stop("shutdown (SIGTERM)")
    assert out.command.is_stop and out.command.reason == "shutdown (SIGTERM)"
    assert ("info", "shutdown (SIGTERM)") in log


@pytest.mark.parametrize(
    ("colour", "label", "expected"),
    [((255, 0, 0), 0, (0.3, -0.5)), ((0, 255, 0), 1, (0.5, 0.0)), ((0, 0, 255), 2, (0.3, 0.5))],
)
def test_cnn_backup_with_a_real_onnx_model(
    tmp_path: Path, colour: tuple[int, int, int], label: int, expected: tuple[float, float]
) -> None:
    pytest.importorskip("onnx")
    s = make(Log(), **{"planner.model": str(tiny_model(tmp_path))})
    assert s.model_error is None
    out = feed(s, *solid(colour), stamp=1.0)
    assert out is not None
    cmd = out.command
    # no valid depth -> the CNN decides; the command is the configured one for its class
    # (cnn.left / center / right defaults: camera at the left side -> turn right)
    assert cmd.source is Source.CNN
    assert (cmd.linear_m_s, cmd.angular_rad_s) == expected
    assert cmd.probabilities is not None
    assert int(np.argmax(cmd.probabilities)) == label and max(cmd.probabilities) > 0.99


class _OtherLabels:
    """A classifier double (the only kind allowed): one trained on other classes."""

    labels = ("a", "b", "c")

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        return np.array([1.0, 0.0, 0.0])


def test_a_model_the_planner_refuses_stops_with_the_reason() -> None:
    log = Log()
    params = ParamState({"planner.model": "other.onnx"})
    s = PlannerSession(params, 0.0, log, loader=lambda _spec: _OtherLabels())
    assert s.model_error is not None
    assert s.model_error.startswith("model 'other.onnx' refused: classifier labels ('a', 'b', 'c')")
    out = feed(s, *lane_pair(15.0), stamp=1.0)
    assert out is not None and out.command.is_stop and out.command.reason == s.model_error


def test_a_parameter_change_applies_and_is_logged() -> None:
    log = Log()
    s = make(log)
    first = feed(s, *lane_pair(0.0), stamp=1.0)
    assert s.apply_params({"control.max_linear_m_s": 0.5}) is None
    assert log.texts("info")[-1] == 'parameters set: {"control.max_linear_m_s": 0.5}'
    second = feed(s, *lane_pair(0.0), stamp=1.1)
    assert first is not None and second is not None
    assert second.command.linear_m_s == pytest.approx(first.command.linear_m_s / 2)
    assert s.config.planner.control.max_linear_m_s == 0.5
    assert s.apply_params({"control.max_linear_m_s": 1}) is None  # an int for a float is fine


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [
        ("control.max_linear_m_s", 5.0, "control.max_linear_m_s: 5.0 is above the maximum 2.0"),
        ("ros.watchdog_timeout_s", "soon", "ros.watchdog_timeout_s: expected a number, got 'soon'"),
        (
            "ros.cmd_topic",
            "/elsewhere",
            "ros.cmd_topic: can only be set at start-up (restart the node)",
        ),
        # the reliability review (finding 2 and 3): each of these was accepted at run time
        (
            "cnn.center",
            [100.0, 0.0],
            "cnn.center: [100.0, 0.0]: linear 100.0 m/s is above the largest "
            "control.max_linear_m_s (2.0)",
        ),
        (
            "cnn.left",
            [0.3, -5.0],
            "cnn.left: [0.3, -5.0]: angular -5.0 rad/s is beyond the largest "
            "control.max_angular_rad_s (4.0) in magnitude",
        ),
        ("camera.color.cx", float("inf"), "camera.color.cx: inf is not finite"),
        ("lane.gain_rad_s_per_m", float("inf"), "lane.gain_rad_s_per_m: inf is not finite"),
        (
            "obstacle.min_pixels",
            10**9,
            "obstacle.min_pixels: 1000000000 is above the maximum 76800",
        ),
        # a top speed below a class command: the command must come down first
        (
            "control.max_linear_m_s",
            0.3,
            "cnn.center: [0.5, 0.0]: linear 0.5 m/s is above control.max_linear_m_s (0.3)",
        ),
    ],
)
def test_a_refused_parameter_change_says_why_and_changes_nothing(
    name: str, value: object, reason: str
) -> None:
    log = Log()
    s = make(log)
    before = dict(s.params.flat)
    assert s.apply_params({name: value}) == reason
    assert log.texts("warn") == [f"parameter change refused: {reason}"]
    assert s.params.flat == before and s.config_error is None


def test_parameters_that_are_not_vinenavs_are_left_to_the_middleware() -> None:
    log = Log()
    s = make(log)
    log.clear()
    assert s.apply_params({"use_sim_time": True}) is None
    assert log == []


def test_started_with_a_bad_value_a_change_elsewhere_keeps_it_stopped_the_fix_drives() -> None:
    log = Log()
    s = make(log, **{"control.max_linear_m_s": 9.0})
    bad = "control.max_linear_m_s: 9.0 is above the maximum 2.0"
    assert s.config_error == bad
    assert log.texts("error") == [f"invalid configuration, the robot stays stopped: {bad}"]
    # accepted, so the bad value can be fixed in steps, but still stopped
    assert s.apply_params({"control.max_angular_rad_s": 1.0}) is None
    out = feed(s, *lane_pair(0.0), stamp=1.0)
    assert out is not None and out.command.reason == bad
    assert s.apply_params({"control.max_linear_m_s": 0.8}) is None
    assert s.config_error is None
    out = feed(s, *lane_pair(0.0), stamp=1.1)
    assert out is not None and out.command.source is Source.DEPTH


def test_a_config_error_of_the_node_stops_until_a_valid_change() -> None:
    # e.g. ROS 1's unreadable --params-file; the parameters themselves are fine
    log = Log()
    s = PlannerSession(node_params(), 0.0, log, config_error="x: gone")
    out = feed(s, *lane_pair(0.0), stamp=1.0)
    assert out is not None and out.command.reason == "x: gone"
    assert s.health(1.0) == Health(ERROR, "invalid configuration: x: gone", s.health(1.0).values)
    assert s.apply_params({"control.max_linear_m_s": 0.8}) is None
    out = feed(s, *lane_pair(0.0), stamp=1.1)
    assert out is not None and out.command.source is Source.DEPTH


def test_a_colour_frame_out_of_order_stops_with_the_streams_name() -> None:
    log = Log()
    s = make(log)
    d, c = lane_pair(0.0)
    assert feed(s, d, c, stamp=2.0) is not None
    out = s.on_image("color", img(c, 2.0), 0.2)  # a duplicate
    check_fault(
        out,
        log,
        r"^color frame out of order: stamp 2.000000 s is not after the previous 2.000000 s",
    )
    assert out is not None and out.stamp_s == 2.0
    values = dict(s.health(0.3).values)
    assert (values["color frames"], values["pairs"], values["faults"]) == ("2", "1", "1")


def test_a_non_finite_command_never_leaves_the_session() -> None:
    # The planner's own guard (core.planner._with): a classifier output of inf makes the
    # CNN branch refuse, so no infinity reaches Twist.
    class _Inf:
        labels = ("left", "center", "right")

        def predict(self, rgb: np.ndarray) -> np.ndarray:
            return np.array([np.inf, 0.0, 0.0])

    params = ParamState({"planner.model": "inf.onnx"})
    s = PlannerSession(params, 0.0, Log(), loader=lambda _spec: _Inf())
    out = feed(s, *solid((255, 0, 0)), stamp=1.0)
    assert out is not None and out.command.is_stop
    assert out.command.reason.endswith("classifier output invalid: [inf, 0.0, 0.0]")


def test_a_frozen_camera_stops_with_the_reason() -> None:
    # finding 14: the same image re-sent with fresh stamps drove 150 of 150 pairs
    s = make(Log())
    pair = lane_pair(15.0)
    outs = [feed(s, *pair, stamp=1.0 + i / 20, now=0.1 + i / 20) for i in range(16)]
    sources = [o.command.source for o in outs if o is not None]
    assert sources[:11] == [Source.DEPTH] * 11  # 0.5 s of one picture at 20 Hz
    last = outs[-1]
    assert last is not None and last.command.is_stop
    assert last.command.reason == (
        "frozen camera: the same frame for 0.75 s (planner.max_frozen_s 0.5)"
    )
    out = feed(s, *lane_pair(-15.0), stamp=1.8, now=0.9)  # the camera moves again
    assert out is not None and out.command.source is Source.DEPTH


def test_disabled_gives_states_only_and_a_silent_watchdog() -> None:
    from vinenav.ros.session import DISABLED

    log = Log()
    s = make(log, **{"ros.start_enabled": False})
    out = feed(s, *lane_pair(15.0), stamp=1.0)
    assert out is not None and out.drive is False
    assert (out.command.source, out.command.reason, out.command.is_stop) == (
        Source.STOP,
        DISABLED,
        True,
    )
    assert s.tick(5.0) is None  # frames long gone: still nothing while disabled
    assert s.stop("shutdown (SIGINT)").drive is False  # not even the last zero
    assert s.health(5.0).message == "disabled (~/enable)"
    assert s.set_enabled(False, 5.0) == (None, "already disabled")
    assert s.set_enabled(True, 5.0) == (None, "enabled")
    assert ("info", "enabled by ~/enable") in log
    out = feed(s, *lane_pair(15.0), stamp=1.1, now=5.1)
    assert out is not None and out.drive and out.command.source == Source.DEPTH
    zero, said = s.set_enabled(False, 5.2, "the GNSS planner")
    assert said == "disabled" and zero is not None and zero.drive
    assert (zero.command.is_stop, zero.command.reason) == (True, "disabled by the GNSS planner")


def _camera_info(width: int, height: int, k: list[float], frame_id: str = "") -> object:
    msg = pytest.importorskip("sensor_msgs.msg").CameraInfo(width=width, height=height, k=k)
    msg.header.frame_id = frame_id
    return msg


def test_camera_info_scaled_to_the_frame() -> None:
    log = Log()
    s = make(log)
    out = feed(s, *lane_pair(0.0), stamp=1.0)
    assert out is not None and out.info["intrinsics"]["source"] == "camera.color"
    k = [925.0, 0.0, 640.0, 0.0, 925.0, 360.0, 0.0, 0.0, 1.0]
    assert s.on_camera_info(_camera_info(1280, 720, k)) is None
    out = feed(s, *lane_pair(0.0), stamp=1.1)
    assert out is not None
    got = out.info["intrinsics"]
    assert (got["source"], got["width"], got["height"]) == ("camera_info", W, H)
    want = (925.0 * W / 1280, 925.0 * H / 720, 640.0 * W / 1280, 360.0 * H / 720)
    assert (got["fx"], got["fy"], got["cx"], got["cy"]) == pytest.approx(want)
    assert any("the aspect ratios differ" in t for t in log.texts("warn"))
    # a camera_info that is no camera: ignored with the reason, the last good one stays
    bad = s.on_camera_info(_camera_info(1280, 720, [0.0] * 9))
    assert (
        bad == "camera_info ignored: CameraInfo message: focal lengths fx 0, fy 0 must be positive"
    )
    out = feed(s, *lane_pair(0.0), stamp=1.2)
    assert out is not None and out.info["intrinsics"]["fx"] == pytest.approx(want[0])


def test_use_camera_info_false_keeps_the_parameters() -> None:
    s = make(Log(), **{"ros.use_camera_info": False})
    k = [925.0, 0.0, 640.0, 0.0, 925.0, 360.0, 0.0, 0.0, 1.0]
    assert s.on_camera_info(_camera_info(1280, 720, k)) is None
    out = feed(s, *lane_pair(0.0), stamp=1.0)
    assert out is not None and out.info["intrinsics"]["source"] == "camera.color"


def test_unaligned_frames_with_aligned_false_drive() -> None:
    """camera.aligned false: depth in its own frame is right, a shared frame_id is refused."""
    s = make(Log(), **{"camera.aligned": False})
    d, c = lane_pair(0.0)

    def pair(depth_frame: str, stamp: float) -> Output | None:
        s.on_image("depth", replace(img(d, stamp), frame_id=depth_frame), 0.1)
        return s.on_image("color", replace(img(c, stamp), frame_id="cam_color"), 0.1)

    out = pair("cam_depth", 1.0)
    assert out is not None and out.command.source == Source.DEPTH
    out = pair("cam_color", 1.1)
    assert out is not None and out.command.reason == (
        "depth and colour share frame_id 'cam_color' (aligned depth), but camera.aligned is "
        "false: set camera.aligned true"
    )
