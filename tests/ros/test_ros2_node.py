"""The ROS 2 node for real: a node process, this test as the camera driver and consumer.

Runs under Fast DDS inside ``unshare -n`` (loopback only) with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, as scripts/test.sh does.
"""

from __future__ import annotations

import importlib.util
import itertools
import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ros_helpers import (
    FAULTS,
    H,
    Raw,
    W,
    depth_raw,
    lane_pair,
    rgb_raw,
    row_end_side,
    solid,
    tiny_model,
    wall,
)

pytestmark = pytest.mark.ros2
rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Twist, TwistStamped  # noqa: E402
from rcl_interfaces.msg import Log  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402
from std_msgs.msg import String  # noqa: E402

LAUNCH = Path(__file__).resolve().parents[2] / "src/vinenav/ros/launch/vinenav.launch.py"
DEPTH = "/camera/camera/aligned_depth_to_color/image_raw"
COLOUR = "/camera/camera/color/image_raw"
_ms = itertools.count(1_000_000, 100)  # frame stamps in ms, 100 ms apart, never reused


def launch_module() -> Any:
    spec = importlib.util.spec_from_file_location("vinenav_launch", LAUNCH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class Driver:
    """Publishes camera frames; records what the node publishes."""

    def __init__(self, tag: str, prefix: str = "", twist_stamped: bool = True) -> None:
        self.node = rclpy.create_node(f"vinenav_test_{tag}")
        self.prefix = prefix
        qos = qos_profile_sensor_data
        self.pubs = {
            "depth": self.node.create_publisher(Image, prefix + DEPTH, qos),
            "colour": self.node.create_publisher(Image, prefix + COLOUR, qos),
        }
        self.cmds: list[Any] = []
        self.states: list[dict[str, Any]] = []
        self.logs: list[Any] = []
        self.diags: list[Any] = []
        self.debug: list[Any] = []
        cmd_type = TwistStamped if twist_stamped else Twist
        self.cmd_sub = self.node.create_subscription(
            cmd_type, prefix + "/cmd_vel", self.cmds.append, 50
        )
        self.state_sub = self.node.create_subscription(
            String, prefix + "/vinenav/state", lambda m: self.states.append(json.loads(m.data)), 50
        )
        # transient local: the log lines from before this subscription matched arrive too
        rosout_qos = QoSProfile(depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(Log, "/rosout", self.logs.append, rosout_qos)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diags.append, 10)
        self.debug_sub = self.node.create_subscription(
            Image, prefix + "/vinenav/debug_image", self.debug.append, 5
        )

    def spin_until(self, pred: Callable[[], bool], timeout: float = 8.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            rclpy.spin_once(self.node, timeout_sec=0.02)
        return pred()

    def wait_ready(self, proc: subprocess.Popen[bytes], timeout: float = 30.0) -> None:
        ok = self.spin_until(
            lambda: (
                proc.poll() is not None
                or (
                    self.pubs["depth"].get_subscription_count() > 0
                    and self.pubs["colour"].get_subscription_count() > 0
                    and self.cmd_sub.get_publisher_count() > 0
                    and self.state_sub.get_publisher_count() > 0
                )
            ),
            timeout,
        )
        assert ok and proc.poll() is None, "the node did not come up"
        # Discovery is matched on both sides only once a frame gets its answer: send until then.
        for _ in range(30):
            ms = self.send_pair(*lane_pair(0.0))
            if self.spin_until(lambda ms=ms: self._state(ms) is not None, 1.0):
                return
        raise AssertionError("the node never answered a frame")

    def send(self, stream: str, raw: Raw, ms: int) -> None:
        msg = Image(
            height=raw.height,
            width=raw.width,
            encoding=raw.encoding,
            step=raw.step,
            is_bigendian=int(raw.is_bigendian),
        )
        msg.data = raw.data
        msg.header.stamp.sec, msg.header.stamp.nanosec = ms // 1000, (ms % 1000) * 1_000_000
        msg.header.frame_id = "camera_color_optical_frame"
        self.pubs[stream].publish(msg)

    def send_pair(self, depth: Raw, colour: Raw, ms: int | None = None) -> int:
        ms = next(_ms) if ms is None else ms
        self.send("depth", depth, ms)
        self.send("colour", colour, ms)
        return ms

    def _state(self, ms: int) -> dict[str, Any] | None:
        for s in self.states:
            if s["stamp"] is not None and abs(s["stamp"] - ms / 1000) < 1e-6:
                return s
        return None

    def state_for(self, ms: int, timeout: float = 8.0) -> dict[str, Any]:
        ok = self.spin_until(lambda: self._state(ms) is not None, timeout)
        assert ok, f"no state for stamp {ms} ms"
        found = self._state(ms)
        assert found is not None
        return found

    def cmd_for(self, ms: int) -> Any:
        key = (ms // 1000, (ms % 1000) * 1_000_000)

        def find() -> Any:
            stamps = ((c, (c.header.stamp.sec, c.header.stamp.nanosec)) for c in self.cmds)
            return next((c for c, k in stamps if k == key), None)

        assert self.spin_until(lambda: find() is not None, 5.0), f"no command for {ms} ms"
        return find()

    def logged(self, pattern: str, level: int | None = None, timeout: float = 5.0) -> bool:
        rx = re.compile(pattern)
        return self.spin_until(
            lambda: any(
                rx.search(m.msg) and m.name == "vinenav" and (level is None or m.level == level)
                for m in self.logs
            ),
            timeout,
        )


def start(cmd: list[str], log_path: Path) -> subprocess.Popen[bytes]:
    out = open(log_path, "wb")  # noqa: SIM115 - lives as long as the process
    return subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=os.environ.copy())


def stop(proc: subprocess.Popen[bytes], sig: int = signal.SIGTERM) -> int:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


@pytest.fixture(scope="module")
def ros_context(ros_home: str) -> Iterator[None]:
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST", (
        "run the ROS 2 tests inside `unshare -n` with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST "
        "(scripts/test.sh does)"
    )
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.fixture(scope="module")
def node(ros_context: None, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Driver]:
    """A node in dual mode without a model (the depth layer drives, else it stops)."""
    log = tmp_path_factory.mktemp("ros2") / "node.log"
    cmd = launch_module().node_command(overrides={"planner.model": "none"})
    proc = start(cmd, log)
    driver = Driver("a")
    try:
        driver.wait_ready(proc)
        yield driver
    finally:
        stop(proc)
        driver.node.destroy_node()


@pytest.mark.parametrize("yaw", [15.0, -15.0])
def test_turns_towards_the_row_end(node: Driver, yaw: float) -> None:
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


def test_bgr8_colour_is_accepted(node: Driver) -> None:
    ms = node.send_pair(*lane_pair(-15.0, "bgr8"))
    state = node.state_for(ms)
    assert state["source"] == "depth"
    assert np.sign(state["angular"]) == -row_end_side(-15.0)


def test_obstacle_stops(node: Driver) -> None:
    depth, rgb = wall()
    ms = node.send_pair(depth_raw(depth), rgb_raw(rgb))
    state = node.state_for(ms)
    assert state["source"] == "obstacle"
    cmd = node.cmd_for(ms)
    assert (cmd.twist.linear.x, cmd.twist.angular.z) == (0.0, 0.0)


@pytest.mark.parametrize("fault", list(FAULTS))
def test_bad_input_stops_with_a_logged_reason(node: Driver, fault: str) -> None:
    make, pattern = FAULTS[fault]
    ms = node.send_pair(*make(*lane_pair(15.0)))
    state = node.state_for(ms)
    assert re.search(pattern, state["reason"]), state
    assert state["source"] == "stop"
    cmd = node.cmd_for(ms)
    assert (cmd.twist.linear.x, cmd.twist.angular.z) == (0.0, 0.0)
    assert node.logged(pattern + r".*zero velocity", level=Log.WARN)
    # the node lives on: the next good pair drives again
    ok = node.send_pair(*lane_pair(15.0))
    assert node.state_for(ok)["source"] == "depth"


def test_frames_out_of_order(node: Driver) -> None:
    d, c = lane_pair(15.0)
    first = node.send_pair(d, c)
    node.state_for(first)
    late = first - 50  # older than the frame before it
    node.send("depth", d, late)
    state = node.state_for(late)
    assert re.match(
        r"depth frame out of order: stamp \d+\.\d+ s is not after the previous", state["reason"]
    )
    assert node.cmd_for(late).twist.linear.x == 0.0
    assert node.logged(r"depth frame out of order.*zero velocity")


def test_watchdog_stops_when_the_camera_stops(node: Driver) -> None:
    ms = node.send_pair(*lane_pair(0.0))
    assert node.state_for(ms)["source"] == "depth"
    seen = len(node.states)
    # no more frames: within the 0.5 s timeout (+ a 0.1 s check period) a zero must come
    t0 = time.monotonic()
    assert node.spin_until(
        lambda: any(s["reason"].startswith("watchdog:") for s in node.states[seen:]), 3.0
    )
    waited = time.monotonic() - t0
    assert waited >= 0.4  # not before the timeout
    wd = next(s for s in node.states[seen:] if s["reason"].startswith("watchdog:"))
    assert re.match(
        r"watchdog: newest (depth|colour) frame is 0\.\d\d s old \(timeout 0\.50 s\)", wd["reason"]
    )
    assert (wd["linear"], wd["angular"], wd["stamp"]) == (0.0, 0.0, None)
    assert node.logged(r"watchdog: newest", level=Log.WARN)
    # the camera comes back: commands flow again
    back = node.send_pair(*lane_pair(0.0))
    assert node.state_for(back)["source"] == "depth"


def _set(node: Driver, params: list[Parameter]) -> list[Any]:
    client = AsyncParameterClient(node.node, "vinenav")
    assert client.wait_for_services(timeout_sec=10.0)
    future = client.set_parameters(params)
    assert node.spin_until(future.done, 10.0)
    return list(future.result().results)


def test_parameter_change_takes_effect_and_bad_values_are_refused(node: Driver) -> None:
    frames = lane_pair(0.0)
    before = node.state_for(node.send_pair(*frames))
    (res,) = _set(node, [Parameter("control.max_linear_m_s", value=0.5)])
    assert res.successful
    after = node.state_for(node.send_pair(*frames))
    # v = v_max (1 - d^2/(w/2)^2): the same frame at half v_max gives half the speed
    assert after["linear"] == pytest.approx(before["linear"] / 2)

    (bad,) = _set(node, [Parameter("control.max_linear_m_s", value=5.0)])
    assert not bad.successful
    assert bad.reason == "control.max_linear_m_s: 5.0 is above the maximum 2.0"
    assert node.logged(
        r"parameter change refused: control.max_linear_m_s: 5.0 is above the maximum 2.0"
    )
    (wrong_type,) = _set(node, [Parameter("ros.watchdog_timeout_s", value="soon")])
    assert not wrong_type.successful
    assert wrong_type.reason == "ros.watchdog_timeout_s: expected a number, got 'soon'"
    (startup,) = _set(node, [Parameter("ros.cmd_topic", value="/elsewhere")])
    assert not startup.successful
    assert "read-only" in startup.reason  # rclpy refuses it before vinenav sees it
    still = node.state_for(node.send_pair(*frames))
    assert still["linear"] == pytest.approx(after["linear"])  # the refused value never applied
    (res,) = _set(node, [Parameter("control.max_linear_m_s", value=1)])  # an int is fine
    assert res.successful
    (sim_time,) = _set(node, [Parameter("use_sim_time", value=False)])  # rclpy's own: untouched
    assert sim_time.successful


def test_cnn_backup_after_loading_a_model_at_run_time(node: Driver, tmp_path: Path) -> None:
    pytest.importorskip("onnx")
    (res,) = _set(node, [Parameter("planner.model", value=str(tiny_model(tmp_path)))])
    assert res.successful
    try:
        for colour, angular, label in (((255, 0, 0), -0.5, "left"), ((0, 0, 255), 0.5, "right")):
            ms = node.send_pair(*solid(colour))
            state = node.state_for(ms)
            # no valid depth -> the CNN: camera at the left side -> turn right (cnn.left)
            assert (state["source"], state["linear"], state["angular"]) == ("cnn", 0.3, angular)
            assert max(state["probabilities"], key=state["probabilities"].get) == label
            assert node.cmd_for(ms).twist.angular.z == angular
    finally:
        _set(node, [Parameter("planner.model", value="none")])


def test_parameters_are_described(node: Driver) -> None:
    client = AsyncParameterClient(node.node, "vinenav")
    assert client.wait_for_services(timeout_sec=10.0)
    future = client.describe_parameters(["control.max_linear_m_s", "ros.cmd_topic"])
    assert node.spin_until(future.done, 10.0)
    lin, topic = future.result().descriptors
    assert lin.description == "linear velocity at d = 0"
    assert lin.additional_constraints == ">= 0.0; <= 2.0"
    assert not lin.read_only and topic.read_only


def test_diagnostics(node: Driver) -> None:
    node.send_pair(*lane_pair(0.0))
    seen = len(node.diags)  # only diagnostics published during this test

    def planner_status() -> Any:
        for arr in reversed(node.diags[seen:]):
            for st in arr.status:
                if st.name == "vinenav: planner":
                    return st
        return None

    assert node.spin_until(lambda: planner_status() is not None, 5.0)
    values = {kv.key: kv.value for kv in planner_status().values}
    assert int(values["pairs"]) >= 1
    assert values["mode"] == "dual" and values["model"] == "none"


def test_missing_model_twist_debug_image_and_shutdown(ros_context: None, tmp_path: Path) -> None:
    """Twist commands, a model that is not there, the debug image, then SIGINT."""
    missing = tmp_path / "no_such_model.onnx"
    p = "/b"
    overrides = {
        "planner.model": str(missing),
        "ros.cmd_type": "twist",
        "ros.publish_debug_image": True,
        "ros.depth_topic": p + DEPTH,
        "ros.color_topic": p + COLOUR,
        "ros.cmd_topic": p + "/cmd_vel",
        "ros.state_topic": p + "/vinenav/state",
        "ros.debug_image_topic": p + "/vinenav/debug_image",
    }
    cmd = launch_module().node_command(overrides=overrides, name="vinenav_b")
    proc = start(cmd, tmp_path / "node_b.log")
    driver = Driver("b", prefix=p, twist_stamped=False)
    try:
        driver.wait_ready(proc)
        assert driver.spin_until(lambda: driver.debug_sub.get_publisher_count() > 0)
        ms = driver.send_pair(*lane_pair(15.0))
        state = driver.state_for(ms)
        assert state["source"] == "stop"
        assert state["reason"].startswith(f"model '{missing}' unavailable: ")
        assert driver.spin_until(lambda: bool(driver.cmds) and bool(driver.debug))
        assert (driver.cmds[-1].linear.x, driver.cmds[-1].angular.z) == (0.0, 0.0)
        img = driver.debug[-1]
        assert (img.encoding, img.height, img.width, img.step) == ("rgb8", H, W, 3 * W)
        # a good frame, then SIGINT: the last command must be a zero with the reason
        driver.send_pair(*lane_pair(0.0))
        seen = len(driver.states)
        proc.send_signal(signal.SIGINT)
        assert driver.spin_until(
            lambda: any(s["reason"] == "shutdown (SIGINT)" for s in driver.states[seen:]), 10.0
        )
        assert proc.wait(timeout=15) == 0
        assert (driver.cmds[-1].linear.x, driver.cmds[-1].angular.z) == (0.0, 0.0)
    finally:
        stop(proc)
        driver.node.destroy_node()


def test_bench_writes_its_json(ros_home: str, tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    cmd = [sys.executable, "-m", "vinenav", "bench", "middleware", "--frames", "12"]
    cmd += ["--size", "160x120"]
    # Another domain, so the module's node does not answer the bench's frames too.
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str((int(os.environ.get("ROS_DOMAIN_ID", "0")) + 50) % 100),
    }
    subprocess.run([*cmd, "--out", str(out)], check=True, capture_output=True, timeout=120, env=env)
    result = json.loads(out.read_text())
    assert (result["middleware"], result["size"], result["frames_sent"]) == ("ros2", [160, 120], 12)
    assert result["commands_received"] >= 10  # best effort: a frame may be lost, not most
    assert result["sources"]["depth"] >= 1  # the lane frames drive on the depth layer
    assert sum(result["sources"].values()) == result["commands_received"]
    assert 0 < result["latency_ms"]["median"] <= result["latency_ms"]["p95"]


def test_started_with_a_bad_value_stays_up_stopped_until_fixed(
    ros_context: None, tmp_path: Path
) -> None:
    p = "/c"
    overrides = {
        "control.max_linear_m_s": 9.0,
        "ros.depth_topic": p + DEPTH,
        "ros.color_topic": p + COLOUR,
        "ros.cmd_topic": p + "/cmd_vel",
        "ros.state_topic": p + "/vinenav/state",
        "planner.model": "none",
    }
    cmd = launch_module().node_command(overrides=overrides, name="vinenav_c")
    proc = start(cmd, tmp_path / "node_c.log")
    driver = Driver("c", prefix=p)
    try:
        driver.wait_ready(proc)
        state = driver.state_for(driver.send_pair(*lane_pair(0.0)))
        assert state["source"] == "stop"
        assert state["reason"] == "control.max_linear_m_s: 9.0 is above the maximum 2.0"
        client = AsyncParameterClient(driver.node, "vinenav_c")
        assert client.wait_for_services(timeout_sec=10.0)
        future = client.set_parameters([Parameter("control.max_linear_m_s", value=0.8)])
        assert driver.spin_until(future.done, 10.0)
        assert future.result().results[0].successful
        assert driver.state_for(driver.send_pair(*lane_pair(0.0)))["source"] == "depth"
    finally:
        stop(proc)
        driver.node.destroy_node()
