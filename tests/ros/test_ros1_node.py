"""The ROS 1 node for real: a private rosmaster on 127.0.0.1, a node process, this test as
the camera driver and consumer. Runs in .venv-ros1 (Debian's rospy), `-m ros1`."""

from __future__ import annotations

import itertools
import json
import os
import re
import signal
import socket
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
    free_port,
    lane_pair,
    rgb_raw,
    row_end_side,
    wall,
)

pytestmark = pytest.mark.ros1
rospy = pytest.importorskip("rospy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Twist, TwistStamped  # noqa: E402
from rosgraph_msgs.msg import Log  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402
from std_msgs.msg import String  # noqa: E402

PARAMS = Path(__file__).resolve().parents[2] / "src/vinenav/ros/params/vinenav.yaml"
DEPTH = "/camera/camera/aligned_depth_to_color/image_raw"
COLOUR = "/camera/camera/color/image_raw"
_ms = itertools.count(2_000_000, 100)  # frame stamps in ms, never reused


def spin_until(pred: Callable[[], bool], timeout: float = 8.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


@pytest.fixture(scope="module")
def master(ros_home: str) -> Iterator[str]:
    """A private rosmaster on 127.0.0.1; this process becomes the driver node."""
    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    os.environ.update(ROS_MASTER_URI=uri, ROS_IP="127.0.0.1", ROS_HOSTNAME="127.0.0.1")
    log = open(Path(ros_home) / "rosmaster.log", "wb")  # noqa: SIM115
    proc = subprocess.Popen(
        [sys.executable, "/usr/bin/rosmaster", "--core", "-p", str(port)],
        stdout=log,
        stderr=subprocess.STDOUT,
    )

    def up() -> bool:
        with socket.socket() as s:
            return s.connect_ex(("127.0.0.1", port)) == 0

    try:
        assert spin_until(up, 20.0), "rosmaster did not start"
        rospy.init_node("vinenav_test_driver", anonymous=True, disable_signals=True)
        yield uri
    finally:
        rospy.signal_shutdown("tests done")
        proc.terminate()
        proc.wait(timeout=10)
        log.close()


class Driver:
    def __init__(
        self, prefix: str = "", twist_stamped: bool = True, node: str = "/vinenav"
    ) -> None:
        self.node_name = node
        kw = {"queue_size": 10}
        self.pubs = {
            "depth": rospy.Publisher(prefix + DEPTH, Image, **kw),
            "colour": rospy.Publisher(prefix + COLOUR, Image, **kw),
        }
        self.cmds: list[Any] = []
        self.states: list[dict[str, Any]] = []
        self.logs: list[Any] = []
        self.diags: list[Any] = []
        self.debug: list[Any] = []
        cls = TwistStamped if twist_stamped else Twist
        self.subs = [
            rospy.Subscriber(prefix + "/cmd_vel", cls, self.cmds.append),
            rospy.Subscriber(
                prefix + "/vinenav/state", String, lambda m: self.states.append(json.loads(m.data))
            ),
            rospy.Subscriber("/rosout", Log, self.logs.append),
            rospy.Subscriber("/diagnostics", DiagnosticArray, self.diags.append),
            rospy.Subscriber(prefix + "/vinenav/debug_image", Image, self.debug.append),
        ]

    def close(self) -> None:
        for p in self.pubs.values():
            p.unregister()
        for s in self.subs:
            s.unregister()

    def wait_ready(self, proc: subprocess.Popen[bytes]) -> None:
        ok = spin_until(
            lambda: (
                proc.poll() is not None
                or (
                    all(p.get_num_connections() > 0 for p in self.pubs.values())
                    and self.subs[0].get_num_connections() > 0
                    and self.subs[1].get_num_connections() > 0
                )
            ),
            40.0,
        )
        assert ok and proc.poll() is None, "the node did not come up"
        # Connected both ways only once a frame gets its answer: send until then.
        for _ in range(30):
            ms = self.send_pair(*lane_pair(0.0))
            if spin_until(lambda ms=ms: self._state(ms) is not None, 1.0):
                return
        raise AssertionError("the node never answered a frame")

    def send(self, stream: str, raw: Raw, ms: int) -> None:
        msg = Image(
            height=raw.height,
            width=raw.width,
            encoding=raw.encoding,
            step=raw.step,
            is_bigendian=int(raw.is_bigendian),
            data=raw.data,
        )
        msg.header.stamp = rospy.Time(ms // 1000, (ms % 1000) * 1_000_000)
        self.pubs[stream].publish(msg)

    def send_pair(self, depth: Raw, colour: Raw) -> int:
        ms = next(_ms)
        self.send("depth", depth, ms)
        self.send("colour", colour, ms)
        return ms

    def _state(self, ms: int) -> dict[str, Any] | None:
        return next(
            (
                s
                for s in list(self.states)
                if s["stamp"] is not None and abs(s["stamp"] - ms / 1000) < 1e-6
            ),
            None,
        )

    def state_for(self, ms: int) -> dict[str, Any]:
        assert spin_until(lambda: self._state(ms) is not None), f"no state for stamp {ms} ms"
        found = self._state(ms)
        assert found is not None
        return found

    def cmd_for(self, ms: int) -> Any:
        want = rospy.Time(ms // 1000, (ms % 1000) * 1_000_000)

        def find() -> Any:
            return next((c for c in list(self.cmds) if c.header.stamp == want), None)

        assert spin_until(lambda: find() is not None, 5.0), f"no command for {ms} ms"
        return find()

    def logged(self, pattern: str, level: int | None = None) -> bool:
        rx = re.compile(pattern)
        return spin_until(
            lambda: any(
                m.name == self.node_name
                and rx.search(m.msg)
                and (level is None or m.level == level)
                for m in list(self.logs)
            ),
            5.0,
        )


def start(args: list[str], log_path: Path) -> subprocess.Popen[bytes]:
    out = open(log_path, "wb")  # noqa: SIM115 - lives as long as the process
    cmd = [sys.executable, "-m", "vinenav.ros.ros1_node", *args]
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
def node(master: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Driver]:
    """The shipped parameter file, no model, and a fast parameter poll for the tests."""
    log = tmp_path_factory.mktemp("ros1") / "node.log"
    proc = start(
        ["--params-file", str(PARAMS), "_planner/model:=none", "_ros/param_poll_s:=0.2"], log
    )
    driver = Driver()
    try:
        driver.wait_ready(proc)
        yield driver
    finally:
        stop(proc)
        driver.close()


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


def test_bgr8_colour_is_accepted(node: Driver) -> None:
    state = node.state_for(node.send_pair(*lane_pair(-15.0, "bgr8")))
    assert state["source"] == "depth"
    assert np.sign(state["angular"]) == -row_end_side(-15.0)


def test_obstacle_stops(node: Driver) -> None:
    depth, rgb = wall()
    ms = node.send_pair(depth_raw(depth), rgb_raw(rgb))
    assert node.state_for(ms)["source"] == "obstacle"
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
    ok = node.send_pair(*lane_pair(15.0))
    assert node.state_for(ok)["source"] == "depth"


def test_frames_out_of_order(node: Driver) -> None:
    d, c = lane_pair(15.0)
    first = node.send_pair(d, c)
    node.state_for(first)
    late = first - 50
    node.send("depth", d, late)
    state = node.state_for(late)
    assert re.match(
        r"depth frame out of order: stamp \d+\.\d+ s is not after the previous", state["reason"]
    )
    assert node.cmd_for(late).twist.linear.x == 0.0
    assert node.logged(r"depth frame out of order.*zero velocity", level=Log.WARN)


def test_watchdog_stops_when_the_camera_stops(node: Driver) -> None:
    assert node.state_for(node.send_pair(*lane_pair(0.0)))["source"] == "depth"
    seen = len(node.states)
    t0 = time.monotonic()
    assert spin_until(
        lambda: any(s["reason"].startswith("watchdog:") for s in node.states[seen:]), 3.0
    )
    assert time.monotonic() - t0 >= 0.4
    wd = next(s for s in node.states[seen:] if s["reason"].startswith("watchdog:"))
    assert re.match(
        r"watchdog: newest (depth|colour) frame is 0\.\d\d s old \(timeout 0\.50 s\)", wd["reason"]
    )
    assert (wd["linear"], wd["angular"], wd["stamp"]) == (0.0, 0.0, None)
    assert node.logged(r"watchdog: newest", level=Log.WARN)
    assert node.state_for(node.send_pair(*lane_pair(0.0)))["source"] == "depth"


def test_parameter_change_takes_effect_and_bad_values_are_refused(node: Driver) -> None:
    frames = lane_pair(0.0)
    before = node.state_for(node.send_pair(*frames))
    rospy.set_param("/vinenav/control/max_linear_m_s", 0.5)
    assert node.logged(r"parameters set: .*max_linear_m_s", level=Log.INFO)
    after = node.state_for(node.send_pair(*frames))
    # v = v_max (1 - d^2/(w/2)^2): the same frame at half v_max gives half the speed
    assert after["linear"] == pytest.approx(before["linear"] / 2)

    rospy.set_param("/vinenav/control/max_linear_m_s", 5.0)
    assert node.logged(
        r"parameter change refused: control.max_linear_m_s: 5.0 is above the maximum 2.0",
        level=Log.WARN,
    )
    # the refused value is put back on the server
    assert spin_until(lambda: rospy.get_param("/vinenav/control/max_linear_m_s") == 0.5, 3.0)
    rospy.set_param("/vinenav/ros/cmd_topic", "/elsewhere")
    assert node.logged(r"ros.cmd_topic: can only be set at start-up", level=Log.WARN)
    assert spin_until(lambda: rospy.get_param("/vinenav/ros/cmd_topic") == "/cmd_vel", 3.0)
    still = node.state_for(node.send_pair(*frames))
    assert still["linear"] == pytest.approx(after["linear"])
    rospy.set_param("/vinenav/control/max_linear_m_s", 1.0)


def test_every_parameter_is_on_the_server(node: Driver) -> None:
    tree = rospy.get_param("/vinenav")
    assert tree["planner"]["model"] == "none"  # from the command line, over the file
    assert tree["ros"]["watchdog_timeout_s"] == 0.5  # from the file
    assert tree["obstacle"]["roi_x"] == [0.0, 1.0]


def test_diagnostics(node: Driver) -> None:
    node.send_pair(*lane_pair(0.0))
    seen = len(node.diags)  # only diagnostics published during this test

    def status() -> Any:
        for arr in reversed(list(node.diags)[seen:]):
            for st in arr.status:
                if st.name == "vinenav: planner":
                    return st
        return None

    assert spin_until(lambda: status() is not None, 5.0)
    values = {kv.key: kv.value for kv in status().values}
    assert int(values["pairs"]) >= 1
    assert values["mode"] == "dual" and values["model"] == "none"


def test_missing_model_twist_debug_image_and_shutdown(master: str, tmp_path: Path) -> None:
    """Remapped topics, Twist, a model that is not there, the debug image, then SIGINT."""
    missing = tmp_path / "no_such_model.onnx"
    p = "/b"
    args = [
        "__name:=vinenav_b",
        f"_planner/model:={missing}",
        "_ros/cmd_type:=twist",
        "_ros/publish_debug_image:=true",
        f"{DEPTH}:={p}{DEPTH}",
        f"{COLOUR}:={p}{COLOUR}",
        f"/cmd_vel:={p}/cmd_vel",
        f"/vinenav/state:={p}/vinenav/state",
        f"/vinenav/debug_image:={p}/vinenav/debug_image",
    ]
    proc = start(args, tmp_path / "node_b.log")
    driver = Driver(prefix=p, twist_stamped=False, node="/vinenav_b")
    try:
        driver.wait_ready(proc)
        state = driver.state_for(driver.send_pair(*lane_pair(15.0)))
        assert state["source"] == "stop"
        assert state["reason"].startswith(f"model '{missing}' unavailable: ")
        assert spin_until(lambda: bool(driver.cmds) and bool(driver.debug))
        assert (driver.cmds[-1].linear.x, driver.cmds[-1].angular.z) == (0.0, 0.0)
        img = driver.debug[-1]
        assert (img.encoding, img.height, img.width, img.step) == ("rgb8", H, W, 3 * W)
        seen = len(driver.states)
        proc.send_signal(signal.SIGINT)
        assert spin_until(
            lambda: any(s["reason"] == "shutdown (SIGINT)" for s in driver.states[seen:]), 10.0
        )
        assert proc.wait(timeout=15) == 0
        assert (driver.cmds[-1].linear.x, driver.cmds[-1].angular.z) == (0.0, 0.0)
    finally:
        stop(proc)
        driver.close()


def test_bench_writes_its_json(ros_home: str, tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    cmd = [sys.executable, "-m", "vinenav", "bench", "middleware", "--middleware", "ros1"]
    cmd += ["--frames", "12"]
    subprocess.run(
        [*cmd, "--size", "160x120", "--out", str(out)], check=True, capture_output=True, timeout=120
    )
    result = json.loads(out.read_text())
    assert (result["middleware"], result["frames_sent"], result["commands_received"]) == (
        "ros1",
        12,
        12,
    )
    assert result["sources"]["depth"] >= 1  # the lane frames drive on the depth layer
    assert sum(result["sources"].values()) == result["commands_received"]
    assert 0 < result["latency_ms"]["median"] <= result["latency_ms"]["p95"]


def test_a_missing_params_file_keeps_the_node_up_and_stopped(master: str, tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    p = "/c"
    args = ["__name:=vinenav_c", "--params-file", str(missing), "_planner/model:=none"]
    args += [f"{t}:={p}{t}" for t in (DEPTH, COLOUR, "/cmd_vel", "/vinenav/state")]
    proc = start(args, tmp_path / "node_c.log")
    driver = Driver(prefix=p, node="/vinenav_c")
    try:
        driver.wait_ready(proc)
        state = driver.state_for(driver.send_pair(*lane_pair(0.0)))
        assert (state["source"], state["reason"]) == (
            "stop",
            f"{missing}: configuration file not found",
        )
        assert proc.poll() is None
    finally:
        stop(proc)
        driver.close()
