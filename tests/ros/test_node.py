"""The node contract, once, against both middlewares: a real node process, this test as the
camera driver and the consumer.

The ``middleware`` fixture runs every test for ROS 2 (marker ``ros2``: the main suite, .venv,
rclpy under Fast DDS in ``unshare -n``) and for ROS 1 (marker ``ros1``: the ros1 suite,
.venv-ros1, Debian's rospy with a private rosmaster); scripts/test.sh picks one per suite
by marker. The drivers (tests/ros/ros2_driver.py, ros1_driver.py) differ only in how they
talk; what a node must do is written here. Middleware-specific checks (rclpy's parameter
descriptors, the rosmaster's parameter tree, ROS 1's --params-file) live in
test_ros2_node.py and test_ros1_node.py.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ros_helpers import (
    COLOR_FRAME,
    FAULTS,
    GLOBAL_TOPICS,
    H,
    W,
    depth_raw,
    lane_pair,
    recorded_sim_row,
    rgb_raw,
    row_end_side,
    solid,
    tiny_model,
    wall,
)


@pytest.fixture(
    scope="module",
    params=[
        pytest.param("ros2", marks=pytest.mark.ros2),
        pytest.param("ros1", marks=pytest.mark.ros1),
    ],
)
def middleware(request: pytest.FixtureRequest) -> Any:
    """ros2_driver.Middleware or ros1_driver.Middleware (session fixtures in conftest.py)."""
    return request.getfixturevalue(request.param)


@pytest.fixture(scope="module")
def node(middleware: Any, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """A node in dual mode without a model (the depth layer drives, else it stops), with the
    shipped parameter file."""
    log = tmp_path_factory.mktemp(middleware.name) / "node.log"
    driver = middleware.start_node(log, overrides={"planner.model": "none"})
    try:
        yield driver
    finally:
        driver.close()


@pytest.mark.parametrize("yaw", [15.0, -15.0])
def test_turns_towards_the_row_end(node: Any, yaw: float) -> None:
    ms = node.send_pair(*lane_pair(yaw))
    state = node.state_for(ms)
    assert state["source"] == "depth"
    # row end right of the centre (d > 0) -> turn right (angular.z < 0, REP 103)
    side = row_end_side(yaw)
    assert np.sign(state["d_px"]) == side
    cmd = node.cmd_for(ms)
    assert np.sign(cmd.twist.angular.z) == -side
    assert 0.0 < cmd.twist.linear.x < 1.0
    assert cmd.header.frame_id == "base_link"
    assert (cmd.twist.linear.x, cmd.twist.angular.z) == (state["linear"], state["angular"])


def test_bgr8_colour_is_accepted(node: Any) -> None:
    state = node.state_for(node.send_pair(*lane_pair(-15.0, "bgr8")))
    assert state["source"] == "depth"
    assert np.sign(state["angular"]) == -row_end_side(-15.0)


def test_obstacle_stops(node: Any) -> None:
    depth, rgb = wall()
    ms = node.send_pair(depth_raw(depth), rgb_raw(rgb))
    assert node.state_for(ms)["source"] == "obstacle"
    cmd = node.cmd_for(ms)
    assert (cmd.twist.linear.x, cmd.twist.angular.z) == (0.0, 0.0)


@pytest.mark.parametrize("fault", list(FAULTS))
def test_bad_input_stops_with_a_logged_reason(node: Any, fault: str) -> None:
    make, pattern = FAULTS[fault]
    ms = node.send_pair(*make(*lane_pair(15.0)))
    state = node.state_for(ms)
    assert re.search(pattern, state["reason"]), state
    assert state["source"] == "stop"
    cmd = node.cmd_for(ms)
    assert (cmd.twist.linear.x, cmd.twist.angular.z) == (0.0, 0.0)
    assert node.logged(pattern + r".*zero velocity", level="warn")
    # the node lives on: the next good pair drives again
    assert node.state_for(node.send_pair(*lane_pair(15.0)))["source"] == "depth"


def test_frames_out_of_order(node: Any) -> None:
    d, c = lane_pair(15.0)
    first = node.send_pair(d, c)
    node.state_for(first)
    late = first - 50  # older than the frame before it
    node.send("depth", d, late)
    state = node.state_for(late)
    assert re.match(
        rf"depth frame out of order: stamp {late / 1000:.6f} s is not after the previous "
        rf"{first / 1000:.6f} s$",
        state["reason"],
    )
    assert node.cmd_for(late).twist.linear.x == 0.0
    assert node.logged(r"depth frame out of order.*zero velocity", level="warn")
    # the streams restart from the new stamps: the next pair drives again
    assert node.state_for(node.send_pair(d, c))["source"] == "depth"


def test_watchdog_stops_when_the_camera_stops(node: Any) -> None:
    assert node.state_for(node.send_pair(*lane_pair(0.0)))["source"] == "depth"
    seen = len(node.states)
    # no more frames: within the 0.5 s timeout (+ a 0.1 s check period) a zero must come
    t0 = time.monotonic()
    assert node.spin_until(
        lambda: any(s["reason"].startswith("watchdog:") for s in node.states[seen:]), 3.0
    )
    assert time.monotonic() - t0 >= 0.4  # not before the timeout
    wd = next(s for s in node.states[seen:] if s["reason"].startswith("watchdog:"))
    assert re.match(
        r"watchdog: newest (depth|color) frame is 0\.\d\d s old \(timeout 0\.50 s\)", wd["reason"]
    )
    assert (wd["linear"], wd["angular"], wd["stamp"]) == (0.0, 0.0, None)
    assert node.logged(r"watchdog: newest", level="warn")
    # the camera comes back: commands flow again
    assert node.state_for(node.send_pair(*lane_pair(0.0)))["source"] == "depth"


def test_parameter_change_takes_effect_and_bad_values_are_refused(node: Any) -> None:
    name = "control.max_linear_m_s"
    frames = lane_pair(0.0)
    before = node.state_for(node.send_pair(*frames))
    assert node.set_param(name, 0.5) is None
    assert node.logged(rf'parameters set: \{{"{name}": 0.5\}}', level="info")
    after = node.state_for(node.send_pair(*frames))
    # v = v_max (1 - d^2/(w/2)^2): the same frame at half v_max gives half the speed
    assert after["linear"] == pytest.approx(before["linear"] / 2)

    above = f"{name}: 5.0 is above the maximum 2.0"
    refused = node.set_param(name, 5.0)
    assert refused is not None and re.fullmatch(node.range_refusal(name, 0.0, 2.0, 5.0), refused)
    if node.middleware == "ros1":  # (ROS 2: rclpy refuses it by the descriptor's range)
        assert refused == above
        assert node.logged(rf"parameter change refused: {above}", level="warn")
    assert node.spin_until(lambda: node.get_param(name) == 0.5, 3.0)  # the accepted value
    wrong_type = "ros.watchdog_timeout_s: expected a number, got 'soon'"
    assert node.set_param("ros.watchdog_timeout_s", "soon") == wrong_type
    startup = node.set_param("ros.cmd_topic", "/elsewhere")
    assert startup is not None and re.search(node.startup_only_refusal, startup), startup
    assert node.spin_until(lambda: node.get_param("ros.cmd_topic") == "cmd_vel", 3.0)
    still = node.state_for(node.send_pair(*frames))
    assert still["linear"] == pytest.approx(after["linear"])  # the refused values never applied
    assert node.set_param(name, 1) is None  # an int for a float is fine (back to the default)


def test_cnn_backup_after_loading_a_model_at_run_time(node: Any, tmp_path: Path) -> None:
    pytest.importorskip("onnx")  # to build the model (.venv-ros1 has only onnxruntime)
    assert node.set_param("planner.model", str(tiny_model(tmp_path))) is None
    try:
        for colour, angular, label in (((255, 0, 0), -0.5, "left"), ((0, 0, 255), 0.5, "right")):
            ms = node.send_pair(*solid(colour))
            state = node.state_for(ms)
            # no valid depth -> the CNN: camera at the left side -> turn right (cnn.left)
            assert (state["source"], state["linear"], state["angular"]) == ("cnn", 0.3, angular)
            assert max(state["probabilities"], key=state["probabilities"].get) == label
            assert node.cmd_for(ms).twist.angular.z == angular
    finally:
        assert node.set_param("planner.model", "none") is None


def test_diagnostics(node: Any) -> None:
    node.send_pair(*lane_pair(0.0))
    seen = len(node.diags)  # only diagnostics published during this test
    assert node.spin_until(lambda: node.planner_status(seen) is not None, 5.0)
    status = node.planner_status(seen)
    values = {kv.key: kv.value for kv in status.values}
    assert int(values["pairs"]) >= 1 and int(values["color frames"]) >= 1
    assert values["mode"] == "dual" and values["model"] == "none"

    # Which camera mount the obstacle check used, and whether the ground confirmed it (the
    # middleware may publish diagnostics while the first pair is still being planned).
    def mount() -> str:
        st = node.planner_status(seen)
        return "-" if st is None else {kv.key: kv.value for kv in st.values}.get("mount", "-")

    assert node.spin_until(lambda: mount() != "-", 5.0)
    assert re.fullmatch(
        r"\d\.\d{3} m, pitch [+-]\d+\.\d\d deg, roll [+-]\d+\.\d\d deg "
        r"\((configured|estimated from the ground); \d+ fits, \d+ refused\)",
        mount(),
    ), mount()
    assert status.hardware_id == "vinenav"


def test_every_topic_lands_under_the_namespace(middleware: Any, tmp_path: Path) -> None:
    """Started with ``__ns:=/j100_0001`` (a Clearpath robot's namespace) and the defaults: the
    camera and command topics are relative, state and debug image private (under the node's
    name); only the conventional global topics stay at the root."""
    ns = "/j100_0001"
    driver = middleware.start_node(
        tmp_path / "node_ns.log", "vinenav", ns, {"planner.model": "none"}
    )
    try:
        wanted = {f"{ns}/cmd_vel", f"{ns}/vinenav/state", f"{ns}/vinenav/debug_image"}
        # discovery is asynchronous: wait until the graph shows the node's publishers
        assert driver.spin_until(lambda: wanted <= driver.node_topics()[0], 10.0)
        pubs, subs = driver.node_topics()
        assert {ns + middleware.depth_topic, ns + middleware.color_topic} <= subs
        for topic in (pubs | subs) - GLOBAL_TOPICS:
            assert topic.startswith(ns + "/"), topic
        # and it drives there: the driver talks only to the namespaced topics
        assert driver.state_for(driver.send_pair(*lane_pair(15.0)))["source"] == "depth"
    finally:
        driver.close()


def test_missing_model_twist_debug_image_and_shutdown(middleware: Any, tmp_path: Path) -> None:
    """Remapped topics, Twist, a model that is not there, the debug image, then SIGINT."""
    missing = tmp_path / "no_such_model.onnx"
    overrides = {
        "planner.model": str(missing),
        "ros.cmd_type": "twist",
        "ros.publish_debug_image": True,
    }
    driver = middleware.start_node(
        tmp_path / "node_b.log", "vinenav_b", "/b", overrides, twist_stamped=False
    )
    try:
        assert driver.debug_ready()
        state = driver.state_for(driver.send_pair(*lane_pair(15.0)))
        assert state["source"] == "stop"
        assert state["reason"].startswith(f"model '{missing}' unavailable: ")
        assert driver.spin_until(lambda: bool(driver.cmds) and bool(driver.debug))
        assert (driver.cmds[-1].linear.x, driver.cmds[-1].angular.z) == (0.0, 0.0)
        img = driver.debug[-1]
        assert (img.encoding, img.height, img.width, img.step) == ("rgb8", H, W, 3 * W)
        # a frame, then SIGINT: the last command must be a zero with the reason
        driver.send_pair(*lane_pair(0.0))
        seen = len(driver.states)
        driver.proc.send_signal(signal.SIGINT)
        assert driver.spin_until(
            lambda: any(s["reason"] == "shutdown (SIGINT)" for s in driver.states[seen:]), 10.0
        )
        assert driver.proc.wait(timeout=15) == 0
        assert (driver.cmds[-1].linear.x, driver.cmds[-1].angular.z) == (0.0, 0.0)
    finally:
        driver.close()


def test_started_with_a_bad_value_stays_up_stopped_until_fixed(
    middleware: Any, tmp_path: Path
) -> None:
    overrides = {"control.max_linear_m_s": 9.0, "planner.model": "none"}
    driver = middleware.start_node(tmp_path / "node_c.log", "vinenav_c", "/c", overrides)
    try:
        state = driver.state_for(driver.send_pair(*lane_pair(0.0)))
        assert (state["source"], state["reason"]) == (
            "stop",
            "control.max_linear_m_s: 9.0 is above the maximum 2.0",
        )
        assert driver.logged(r"invalid configuration, the robot stays stopped", level="error")
        assert driver.set_param("control.max_linear_m_s", 0.8) is None
        assert driver.state_for(driver.send_pair(*lane_pair(0.0)))["source"] == "depth"
    finally:
        driver.close()


def test_bench_writes_its_json(middleware: Any, tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    cmd = [sys.executable, "-m", "vinenav", "bench", "middleware", "--middleware", middleware.name]
    cmd += ["--frames", "12", "--size", "160x120", "--out", str(out)]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120, env=middleware.bench_env())
    result = json.loads(out.read_text())
    assert (result["middleware"], result["size"], result["frames_sent"]) == (
        middleware.name,
        [160, 120],
        12,
    )
    if middleware.lossless:
        assert result["commands_received"] == 12
    else:  # best effort: a frame may be lost, not most
        assert result["commands_received"] >= 10
    assert result["sources"]["depth"] >= 1  # the lane frames drive on the depth layer
    assert sum(result["sources"].values()) == result["commands_received"]
    assert 0 < result["latency_ms"]["median"] <= result["latency_ms"]["p95"]


def test_typed_telemetry_per_frame(node: Any) -> None:
    """~/source, ~/confidence, ~/lateral_offset_m, ~/heading_error_rad: one value per planned
    frame, the same the state gives."""
    state = node.state_for(node.send_pair(*lane_pair(5.0)))
    assert state["source"] == "depth"  # 5 degrees off the row: the lane walls are seen

    def last(topic: str) -> Any:
        return node.telemetry[topic][-1] if node.telemetry[topic] else None

    # the newest values (each topic delivers in order): the depth window's
    assert node.spin_until(lambda: (last("source"), last("confidence")) == ("depth", 1.0), 5.0)
    # the same heading error and lane offset as the state (float32), REP 103 signs: the row end
    # right of the centre is a heading error to the right (< 0)
    assert node.spin_until(
        lambda: last("heading_error_rad") == pytest.approx(state["heading_rad"], abs=1e-4)
    )
    assert np.sign(last("heading_error_rad")) == -row_end_side(5.0)
    assert state["lateral_m"] > 0.05  # the lane centre right of the camera: we are left of it
    assert last("lateral_offset_m") == pytest.approx(state["lateral_m"], abs=1e-3)
    # a wall: the obstacle stop, no window, no confidence, no lane (NaN, not a stale value)
    depth, rgb = wall()
    node.state_for(node.send_pair(depth_raw(depth), rgb_raw(rgb)))
    assert node.spin_until(lambda: (last("source"), last("confidence")) == ("obstacle", 0.0), 5.0)
    assert node.spin_until(lambda: np.isnan(last("heading_error_rad")), 5.0)
    assert np.isnan(last("lateral_offset_m"))


def _no_command_for(driver: Any, seconds: float, since: int) -> bool:
    """No command arrived from number ``since`` on, for ``seconds`` (the watchdog's timeout is
    0.5 s: a disabled node that still guarded the topic would have sent one)."""
    driver.spin_until(lambda: len(driver.cmds) > since, seconds)
    return len(driver.cmds) == since


def test_disabled_publishes_nothing_on_cmd_vel(middleware: Any, tmp_path: Path) -> None:
    """Started disabled (ros.start_enabled false): frames give a state that says so and no
    command, the watchdog stays silent; ~/enable (std_srvs/SetBool) hands the row over and
    back: one zero when switched off, then nothing again."""
    overrides = {"planner.model": "none", "ros.start_enabled": False}
    driver = middleware.start_node(tmp_path / "node_en.log", "vinenav_en", "/en", overrides)
    try:
        state = driver.state_for(driver.send_pair(*lane_pair(15.0)))
        assert (state["enabled"], state["source"]) == (False, "stop")
        assert state["reason"] == "disabled (~/enable): nothing published on the command topic"
        assert _no_command_for(driver, 1.5, 0)  # no frames, no watchdog zero either
        assert all(not v for v in driver.telemetry.values())

        assert driver.set_enabled(True) == "enabled"
        assert driver.set_enabled(True) == "already enabled"
        ms = driver.send_pair(*lane_pair(15.0))
        state = driver.state_for(ms)
        assert (state["enabled"], state["source"]) == (True, "depth")
        assert driver.cmd_for(ms).twist.linear.x > 0.0
        assert driver.logged(r"enabled by ~/enable", level="info")

        seen = len(driver.cmds)
        assert driver.set_enabled(False) == "disabled"
        # the hand-off: exactly one zero, with the reason on the state topic
        assert driver.spin_until(lambda: len(driver.cmds) > seen, 5.0)
        last = driver.cmds[-1]
        assert (last.twist.linear.x, last.twist.angular.z) == (0.0, 0.0)
        assert driver.spin_until(
            lambda: any(s["reason"] == "disabled by ~/enable" for s in driver.states), 5.0
        )
        after = len(driver.cmds)
        assert after == seen + 1
        state = driver.state_for(driver.send_pair(*lane_pair(15.0)))
        assert (state["enabled"], state["source"]) == (False, "stop")
        assert _no_command_for(driver, 1.5, after)
    finally:
        driver.close()


#: (camera_info width, height, fx, fy, cx, cy) -> the intrinsics of a 160 x 120 frame
CAMERA_INFOS = [
    # the same aspect (4:3): scaled by 0.5 on both axes
    ((320, 240, 193.6, 193.6, 160.0, 120.0), (96.8, 96.8, 80.0, 60.0)),
    # realsense-ros's default colour profile, 1280 x 720: 160 / 1280 = 0.125 across and
    # 120 / 720 = 1/6 down (a squash; the node warns that the aspect differs)
    ((1280, 720, 925.0, 925.0, 640.0, 360.0), (115.625, 925.0 / 6, 80.0, 60.0)),
]


def _intrinsics_once_taken(driver: Any, w: int, h: int, k: tuple[float, ...]) -> dict[str, Any]:
    """The intrinsics the node plans with once it took this camera_info (sent with every pair,
    as a driver does: the first may arrive before the subscription matched)."""
    got: dict[str, Any] = {}

    def taken() -> bool:
        driver.send_camera_info(w, h, k)
        got.update(driver.state_for(driver.send_pair(*lane_pair(0.0)))["intrinsics"])
        return got["source"] == "camera_info" and got["fx"] == pytest.approx(k[0] * 160 / w)

    assert driver.spin_until(taken, 10.0), got
    return got


def test_intrinsics_follow_camera_info(middleware: Any, tmp_path: Path) -> None:
    driver = middleware.start_node(
        tmp_path / "node_ki.log", "vinenav_ki", "/ki", {"planner.model": "none"}
    )
    try:
        state = driver.state_for(driver.send_pair(*lane_pair(0.0)))
        assert state["intrinsics"]["source"] == "camera.color"  # the parameters, until then
        for (w, h, fx, fy, cx, cy), want in CAMERA_INFOS:
            k = (fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0)
            got = _intrinsics_once_taken(driver, w, h, k)
            assert got["source"] == "camera_info"
            assert (got["width"], got["height"]) == (160, 120)
            assert (got["fx"], got["fy"], got["cx"], got["cy"]) == pytest.approx(want)
        assert driver.logged(
            r"camera_info is 1280x720, the depth frames 160x120: intrinsics scaled by "
            r"0\.125 x 0\.167; the aspect ratios differ",
            level="warn",
        )
        # camera_info of another stream (the unaligned depth's frame): refused, with the reason
        k = (193.6, 0.0, 160.0, 0.0, 193.6, 120.0, 0.0, 0.0, 1.0)
        driver.send_camera_info(320, 240, k, frame_id="camera_depth_optical_frame")
        assert driver.spin_until(
            lambda: driver.state_for(driver.send_pair(*lane_pair(0.0)))["source"] == "stop", 10
        )
        state = driver.states[-1]
        assert state["reason"] == (
            "camera_info frame_id 'camera_depth_optical_frame' is not the depth frame's "
            f"'{COLOR_FRAME}': point ros.camera_info_topic at the depth stream's camera_info"
        )
        driver.send_camera_info(320, 240, k)
        assert driver.spin_until(
            lambda: driver.state_for(driver.send_pair(*lane_pair(0.0)))["source"] == "depth", 10
        )
    finally:
        driver.close()


def test_depth_and_colour_frames_must_agree_with_aligned(node: Any) -> None:
    """camera.aligned (the default): depth in the colour's frame. The unaligned depth stream
    (its own optical frame) stops the robot with the reason."""
    ms = node.send_pair(*lane_pair(0.0), depth_frame="camera_depth_optical_frame")
    state = node.state_for(ms)
    assert (state["source"], state["reason"]) == (
        "stop",
        f"depth frame_id 'camera_depth_optical_frame' is not the colour's '{COLOR_FRAME}', "
        "but camera.aligned is true: subscribe to the aligned depth (align_depth.enable:=true) "
        "or set camera.aligned false",
    )
    assert (node.cmd_for(ms).twist.linear.x, node.cmd_for(ms).twist.angular.z) == (0.0, 0.0)
    assert node.state_for(node.send_pair(*lane_pair(0.0)))["source"] == "depth"


@pytest.mark.slow
def test_row_end_fires_once_per_simulated_row(middleware: Any, tmp_path: Path) -> None:
    """A simulated row recorded with ``vinenav run --source sim --record`` played into the node
    frame by frame (with its camera_info): exactly one ~/row_end (std_msgs/UInt32, the count),
    and exactly one state whose row_end says event, near the end of the row."""
    row = recorded_sim_row(tmp_path)
    assert len(row.stamps) > 50
    driver = middleware.start_node(
        tmp_path / "node_r.log", "vinenav_r", "/r", {"planner.model": "none"}
    )
    try:
        seen = len(driver.telemetry["row_end"])
        events = []
        for i in range(len(row.stamps)):
            driver.send_camera_info(*row.camera)  # a driver sends one with every frame
            state = driver.state_for(driver.send_pair(depth_raw(row.depth[i]), rgb_raw(row.rgb[i])))
            assert state["source"] != "stop", state["reason"]
            if state["row_end"] is not None and state["row_end"]["event"]:
                events.append(i)
        assert len(events) == 1, events
        assert events[0] > len(row.stamps) // 2  # declared in the row's second half
        assert driver.spin_until(lambda: len(driver.telemetry["row_end"]) > seen, 5.0)
        driver.spin_until(lambda: len(driver.telemetry["row_end"]) > seen + 1, 1.0)
        assert driver.telemetry["row_end"][seen:] == [1]
        assert driver.logged(r"row end 1: ", level="info")
    finally:
        driver.close()


def test_block_follow_starts_with_the_switch_on_odometry(middleware: Any, tmp_path: Path) -> None:
    """ros.block_follow: the node drives vinenav.core.block's state machine on nav_msgs/Odometry
    and publishes its state on ~/block_state. Without odometry it stops for good with the
    reason; ~/enable true starts a new block from its first row."""
    overrides = {"planner.model": "none", "ros.block_follow": True}
    driver = middleware.start_node(tmp_path / "node_bl.log", "vinenav_bl", "/bl", overrides)
    try:
        state = driver.state_for(driver.send_pair(*lane_pair(5.0)))
        assert (state["source"], state["reason"]) == ("stop", "block stopped row 1/6: no odometry")
        assert driver.spin_until(lambda: bool(driver.block), 5.0)
        assert driver.block[-1] == {
            "phase": "stopped",
            "row": 1,
            "rows": 6,
            "turns": 0,
            "why": "no odometry",
        }
        assert driver.set_enabled(False) == "disabled"
        driver.send_odometry(0.0, 0.0, 0.0)
        assert driver.set_enabled(True) == "enabled"
        assert driver.logged(r"block started: block follow_row row 1/6", level="info")
        for i in range(1, 4):  # driving down the row, 0.1 m a frame
            driver.send_odometry(0.1 * i, 0.0, 0.0)
            state = driver.state_for(driver.send_pair(*lane_pair(5.0)))
            assert state["source"] == "depth", state["reason"]
            assert state["block"]["phase"] == "follow_row"
            assert state["reason"].startswith("block follow_row row 1/6; ")
        assert driver.spin_until(lambda: driver.block[-1]["phase"] == "follow_row", 5.0)
        assert driver.cmds and driver.cmds[-1].twist.linear.x > 0.0
    finally:
        driver.close()
