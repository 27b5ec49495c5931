"""The ROS 2 side of the node contract (tests/ros/test_node.py): starts a node process from the
launch file's command line and plays camera driver and consumer with rclpy.

Runs under Fast DDS inside ``unshare -n`` (loopback only) with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, as scripts/test.sh does. Imported only where rclpy is.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import re
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Log
from rclpy.node import NodeNameNonExistentError
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
from ros_helpers import (
    COLOR,
    COLOR_FRAME,
    DEPTH,
    DEPTH_INFO,
    DriverBase,
    Raw,
    start_process,
    stop_process,
)
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float32, String, UInt32
from std_srvs.srv import SetBool

LAUNCH = Path(__file__).resolve().parents[2] / "src/vinenav/ros/launch/vinenav.launch.py"


def launch_module() -> Any:
    spec = importlib.util.spec_from_file_location("vinenav_launch", LAUNCH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class Driver(DriverBase):
    """Publishes camera frames to one node process; records what it publishes."""

    middleware = "ros2"
    #: how rclpy refuses a read-only (start-up only) parameter, before vinenav sees it
    startup_only_refusal = r"read-only"

    @staticmethod
    def range_refusal(name: str, low: float, high: float, value: float) -> str:
        """How rclpy refuses a value outside the descriptor's FloatingPointRange."""
        return re.escape(f"Parameter {name} out of range Min: {low}, Max: {high}, value: {value}")

    levels = {"debug": Log.DEBUG, "info": Log.INFO, "warn": Log.WARN, "error": Log.ERROR}

    def __init__(self, proc: Any, name: str, prefix: str, twist_stamped: bool) -> None:
        super().__init__()
        # rosout names a node in /b "b.vinenav_b"
        self.proc, self.name, self.namespace = proc, name, prefix or "/"
        self.fqn = f"{prefix}/{name}"
        self.log_name = f"{prefix.strip('/').replace('/', '.')}.{name}" if prefix else name
        self.node = rclpy.create_node(f"vinenav_test_{name}")
        qos = qos_profile_sensor_data
        self.pubs = {
            "depth": self.node.create_publisher(Image, prefix + DEPTH, qos),
            "color": self.node.create_publisher(Image, prefix + COLOR, qos),
        }
        cmd_type = TwistStamped if twist_stamped else Twist
        self.cmd_sub = self.node.create_subscription(
            cmd_type, prefix + "/cmd_vel", self.cmds.append, 50
        )
        self.state_sub = self.node.create_subscription(
            String, self.fqn + "/state", lambda m: self.states.append(json.loads(m.data)), 50
        )
        # transient local: the log lines from before this subscription matched arrive too
        rosout_qos = QoSProfile(depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(Log, "/rosout", self.logs.append, rosout_qos)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diags.append, 10)
        self.debug_sub = self.node.create_subscription(
            Image, self.fqn + "/debug_image", self.debug.append, 5
        )
        self.params = AsyncParameterClient(self.node, self.fqn)
        self.info_pub = self.node.create_publisher(CameraInfo, prefix + DEPTH_INFO, 10)
        for topic, values in self.telemetry.items():
            kind = {"source": String, "row_end": UInt32}.get(topic, Float32)
            self.node.create_subscription(
                kind, f"{self.fqn}/{topic}", lambda m, v=values: v.append(m.data), 50
            )
        self.enable = self.node.create_client(SetBool, self.fqn + "/enable")
        self.odom_pub = self.node.create_publisher(Odometry, prefix + "/odom", 10)
        self.node.create_subscription(
            String, self.fqn + "/block_state", lambda m: self.block.append(json.loads(m.data)), 50
        )

    def close(self) -> None:
        stop_process(self.proc)
        self.node.destroy_node()

    def spin_until(self, pred: Callable[[], bool], timeout: float = 8.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            rclpy.spin_once(self.node, timeout_sec=0.02)
        return pred()

    def wait_ready(self) -> None:
        ok = self.spin_until(
            lambda: (
                self.proc.poll() is not None
                or (
                    all(p.get_subscription_count() > 0 for p in self.pubs.values())
                    and self.cmd_sub.get_publisher_count() > 0
                    and self.state_sub.get_publisher_count() > 0
                )
            ),
            30.0,
        )
        assert ok and self.proc.poll() is None, "the node did not come up"
        self.wait_answering()

    def debug_ready(self) -> bool:
        return self.spin_until(lambda: self.debug_sub.get_publisher_count() > 0)

    def lifecycle_state(self) -> str:
        """The managed node's state label, from its ``~/get_state`` service."""
        from lifecycle_msgs.srv import GetState

        client = self.node.create_client(GetState, self.fqn + "/get_state")
        try:
            assert client.wait_for_service(timeout_sec=20.0), "no lifecycle services"
            future = client.call_async(GetState.Request())
            assert self.spin_until(future.done, 10.0)
            return str(future.result().current_state.label)
        finally:
            self.node.destroy_client(client)

    def transition(self, label: str) -> bool:
        """A lifecycle transition by label (configure, activate, ...) through ``~/change_state``,
        as ``ros2 lifecycle set`` sends it: whether it succeeded (False: refused, or not a
        transition from the current state)."""
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        client = self.node.create_client(ChangeState, self.fqn + "/change_state")
        try:
            assert client.wait_for_service(timeout_sec=10.0)
            future = client.call_async(ChangeState.Request(transition=Transition(label=label)))
            assert self.spin_until(future.done, 10.0)
            return bool(future.result().success)
        finally:
            self.node.destroy_client(client)

    def send_camera_info(
        self, width: int, height: int, k: tuple[float, ...], frame_id: str = COLOR_FRAME
    ) -> None:
        msg = CameraInfo(width=width, height=height, k=list(k))
        msg.header.frame_id = frame_id
        assert self.spin_until(lambda: self.info_pub.get_subscription_count() > 0, 10.0)
        self.info_pub.publish(msg)

    def set_enabled(self, on: bool) -> str:
        assert self.enable.wait_for_service(timeout_sec=10.0)
        future = self.enable.call_async(SetBool.Request(data=on))
        assert self.spin_until(future.done, 10.0)
        result = future.result()
        assert result.success
        return str(result.message)

    def send_odometry(self, x_m: float, y_m: float, yaw_rad: float) -> None:
        msg = Odometry()
        msg.pose.pose.position.x, msg.pose.pose.position.y = x_m, y_m
        msg.pose.pose.orientation.z = math.sin(yaw_rad / 2)
        msg.pose.pose.orientation.w = math.cos(yaw_rad / 2)
        assert self.spin_until(lambda: self.odom_pub.get_subscription_count() > 0, 10.0)
        self.odom_pub.publish(msg)

    def send(self, stream: str, raw: Raw, ms: int, frame_id: str = COLOR_FRAME) -> None:
        msg = Image(
            height=raw.height,
            width=raw.width,
            encoding=raw.encoding,
            step=raw.step,
            is_bigendian=int(raw.is_bigendian),
        )
        msg.data = raw.data
        msg.header.stamp.sec, msg.header.stamp.nanosec = ms // 1000, (ms % 1000) * 1_000_000
        msg.header.frame_id = frame_id
        self.pubs[stream].publish(msg)

    @staticmethod
    def cmd_stamp(cmd: Any) -> tuple[int, int]:
        return (cmd.header.stamp.sec, cmd.header.stamp.nanosec)

    def node_topics(self) -> tuple[set[str], set[str]]:
        """(published, subscribed) topic names of the node, from the ROS graph; none while
        discovery has not seen the node yet (it is asynchronous: how soon depends on what ran
        before in the process)."""
        try:
            pubs = self.node.get_publisher_names_and_types_by_node(self.name, self.namespace)
            subs = self.node.get_subscriber_names_and_types_by_node(self.name, self.namespace)
        except NodeNameNonExistentError:
            return set(), set()
        return {t for t, _ in pubs}, {t for t, _ in subs}

    def set_param(self, name: str, value: Any) -> str | None:
        """Through the node's parameter service: None once taken, else the reason given."""
        assert self.params.wait_for_services(timeout_sec=10.0)
        future = self.params.set_parameters([Parameter(name, value=value)])
        assert self.spin_until(future.done, 10.0)
        (result,) = future.result().results
        return None if result.successful else str(result.reason)

    def get_param(self, name: str) -> Any:
        assert self.params.wait_for_services(timeout_sec=10.0)
        future = self.params.get_parameters([name])
        assert self.spin_until(future.done, 10.0)
        return parameter_value_to_python(future.result().values[0])


class Middleware:
    name = "ros2"
    lossless = False  # images go with sensor-data QoS: best effort
    #: the node's default camera topics in the root namespace
    depth_topic, color_topic = DEPTH, COLOR

    def start_node(
        self,
        log_path: Path,
        name: str = "vinenav",
        prefix: str = "",
        overrides: Mapping[str, Any] | None = None,
        twist_stamped: bool = True,
        lifecycle: bool = False,
    ) -> Driver:
        """A node process from the launch file's command line (the shipped parameter file, then
        ``overrides`` by dotted name; started in the namespace ``prefix``, ``-r __ns:=``) and a
        driver talking to it. ``lifecycle``: the managed node, left unconfigured."""
        cmd = launch_module().node_command(
            overrides=overrides, name=name, namespace=prefix, lifecycle=lifecycle
        )
        driver = Driver(start_process(cmd, log_path), name, prefix, twist_stamped)
        try:
            if lifecycle:
                assert driver.lifecycle_state() == "unconfigured"
            else:
                driver.wait_ready()
        except BaseException:
            driver.close()
            raise
        return driver

    def bench_env(self) -> dict[str, str]:
        # Another domain, so a node of the tests does not answer the bench's frames too.
        domain = (int(os.environ.get("ROS_DOMAIN_ID", "0")) + 50) % 100
        return {**os.environ, "ROS_DOMAIN_ID": str(domain)}


@contextmanager
def middleware() -> Iterator[Middleware]:
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST", (
        "run the ROS 2 tests inside `unshare -n` with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST "
        "(scripts/test.sh does)"
    )
    rclpy.init()
    try:
        yield Middleware()
    finally:
        rclpy.shutdown()
