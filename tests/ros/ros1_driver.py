"""The ROS 1 side of the node contract (tests/ros/test_node.py): a private rosmaster on
127.0.0.1, node processes (``python -m vinenav.ros.ros1_node``), and this process as camera
driver and consumer with rospy. Runs in .venv-ros1 (Debian's rospy); imported only there.
"""

from __future__ import annotations

import json
import math
import os
import re
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import rosgraph
import rospy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from ros_helpers import (
    COLOR_FRAME,
    COLOR_ROS1,
    DEPTH_INFO_ROS1,
    DEPTH_ROS1,
    DriverBase,
    Raw,
    free_port,
    start_process,
    stop_process,
)
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float32, String, UInt32
from std_srvs.srv import SetBool

PARAMS = Path(__file__).resolve().parents[2] / "src/vinenav/ros/params/vinenav_ros1.yaml"


def spin_until(pred: Callable[[], bool], timeout: float = 8.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


def _text(value: Any) -> str:
    return str(value).lower() if isinstance(value, bool) else str(value)


class Driver(DriverBase):
    """Publishes camera frames to one node process; records what it publishes."""

    middleware = "ros1"
    #: how vinenav refuses a start-up only parameter (rospy has no read-only parameters)
    startup_only_refusal = r"can only be set at start-up \(restart the node\)"

    @staticmethod
    def range_refusal(name: str, low: float, high: float, value: float) -> str:
        """How vinenav refuses a value outside the spec's bounds (rospy has no ranges)."""
        return re.escape(name) + rf": {value} is (above the maximum {high}|below the minimum {low})"

    levels = {"debug": Log.DEBUG, "info": Log.INFO, "warn": Log.WARN, "error": Log.ERROR}

    def __init__(self, proc: Any, name: str, prefix: str, twist_stamped: bool) -> None:
        super().__init__()
        self.proc, self.log_name = proc, f"{prefix}/{name}"
        self.fqn = self.log_name
        kw = {"queue_size": 10}
        self.pubs = {
            "depth": rospy.Publisher(prefix + DEPTH_ROS1, Image, **kw),
            "color": rospy.Publisher(prefix + COLOR_ROS1, Image, **kw),
        }
        cls = TwistStamped if twist_stamped else Twist
        self.subs = [
            rospy.Subscriber(prefix + "/cmd_vel", cls, self.cmds.append),
            rospy.Subscriber(
                self.fqn + "/state", String, lambda m: self.states.append(json.loads(m.data))
            ),
            rospy.Subscriber("/rosout", Log, self.logs.append),
            rospy.Subscriber("/diagnostics", DiagnosticArray, self.diags.append),
            rospy.Subscriber(self.fqn + "/debug_image", Image, self.debug.append),
        ]
        for topic, values in self.telemetry.items():
            kind = {"source": String, "row_end": UInt32}.get(topic, Float32)
            self.subs.append(
                rospy.Subscriber(f"{self.fqn}/{topic}", kind, lambda m, v=values: v.append(m.data))
            )
        self.info_pub = rospy.Publisher(prefix + DEPTH_INFO_ROS1, CameraInfo, queue_size=10)
        self.odom_pub = rospy.Publisher(prefix + "/odom", Odometry, queue_size=10)
        self.subs.append(
            rospy.Subscriber(
                self.fqn + "/block_state", String, lambda m: self.block.append(json.loads(m.data))
            )
        )

    def close(self) -> None:
        stop_process(self.proc)
        self.info_pub.unregister()
        self.odom_pub.unregister()
        for p in self.pubs.values():
            p.unregister()
        for s in self.subs:
            s.unregister()

    def spin_until(self, pred: Callable[[], bool], timeout: float = 8.0) -> bool:
        return spin_until(pred, timeout)

    def wait_ready(self) -> None:
        ok = spin_until(
            lambda: (
                self.proc.poll() is not None
                or (
                    all(p.get_num_connections() > 0 for p in self.pubs.values())
                    and self.subs[0].get_num_connections() > 0
                    and self.subs[1].get_num_connections() > 0
                )
            ),
            40.0,
        )
        assert ok and self.proc.poll() is None, "the node did not come up"
        self.wait_answering()

    def debug_ready(self) -> bool:
        return spin_until(lambda: self.subs[4].get_num_connections() > 0)

    def send_camera_info(
        self, width: int, height: int, k: tuple[float, ...], frame_id: str = COLOR_FRAME
    ) -> None:
        msg = CameraInfo(width=width, height=height, K=list(k))
        msg.header.frame_id = frame_id
        assert spin_until(lambda: self.info_pub.get_num_connections() > 0, 10.0)
        self.info_pub.publish(msg)

    def set_enabled(self, on: bool) -> str:
        name = self.fqn + "/enable"
        rospy.wait_for_service(name, timeout=10.0)
        result = rospy.ServiceProxy(name, SetBool)(on)
        assert result.success
        return str(result.message)

    def send_odometry(self, x_m: float, y_m: float, yaw_rad: float) -> None:
        msg = Odometry()
        msg.pose.pose.position.x, msg.pose.pose.position.y = x_m, y_m
        msg.pose.pose.orientation.z = math.sin(yaw_rad / 2)
        msg.pose.pose.orientation.w = math.cos(yaw_rad / 2)
        assert spin_until(lambda: self.odom_pub.get_num_connections() > 0, 10.0)
        self.odom_pub.publish(msg)

    def send(self, stream: str, raw: Raw, ms: int, frame_id: str = COLOR_FRAME) -> None:
        msg = Image(
            height=raw.height,
            width=raw.width,
            encoding=raw.encoding,
            step=raw.step,
            is_bigendian=int(raw.is_bigendian),
            data=raw.data,
        )
        msg.header.stamp = rospy.Time(ms // 1000, (ms % 1000) * 1_000_000)
        msg.header.frame_id = frame_id
        self.pubs[stream].publish(msg)

    @staticmethod
    def cmd_stamp(cmd: Any) -> tuple[int, int]:
        return (cmd.header.stamp.secs, cmd.header.stamp.nsecs)

    def node_topics(self) -> tuple[set[str], set[str]]:
        """(published, subscribed) topic names of the node, from the rosmaster."""
        pubs, subs, _ = rosgraph.Master("/vinenav_test").getSystemState()
        return (
            {t for t, nodes in pubs if self.fqn in nodes},
            {t for t, nodes in subs if self.fqn in nodes},
        )

    def _key(self, name: str) -> str:
        return f"{self.log_name}/{name.replace('.', '/')}"

    def set_param(self, name: str, value: Any) -> str | None:
        """On the parameter server, which the node polls: None once it logged the change as
        set, else the reason it logged for the refusal. (A value equal to the current one is
        no change: the node says nothing.)"""
        since = len(self.logs)
        rospy.set_param(self._key(name), value)
        done = re.compile(rf"^parameters set: .*\"{re.escape(name)}\"|^parameter change refused: ")

        def answer() -> Any:
            mine = (m for m in list(self.logs)[since:] if m.name == self.log_name)
            return next((m for m in mine if done.search(m.msg)), None)

        assert spin_until(lambda: answer() is not None, 10.0), f"no answer to {name}={value!r}"
        msg = answer().msg
        return msg.removeprefix("parameter change refused: ") if "refused" in msg else None

    def get_param(self, name: str) -> Any:
        return rospy.get_param(self._key(name))


class Middleware:
    name = "ros1"
    lossless = True  # TCPROS
    #: the node's default camera topics in the root namespace
    depth_topic, color_topic = DEPTH_ROS1, COLOR_ROS1

    def start_node(
        self,
        log_path: Path,
        name: str = "vinenav",
        prefix: str = "",
        overrides: Mapping[str, Any] | None = None,
        twist_stamped: bool = True,
        params_file: Path | None = PARAMS,
    ) -> Driver:
        """A node process with the shipped ROS 1 parameter file, then ``overrides`` by dotted
        name as private parameters (``_control/max_linear_m_s:=0.5``), in the namespace
        ``prefix`` (``__ns:=``), with a fast parameter poll (and TwistStamped where the driver
        listens for it: ROS 1's default is Twist); and a driver talking to it."""
        args = [f"__name:={name}"]
        if prefix:
            args.append(f"__ns:={prefix}")
        if params_file is not None:
            args += ["--params-file", str(params_file)]
        stamped = {"ros.cmd_type": "twist_stamped"} if twist_stamped else {}
        given = {"ros.param_poll_s": 0.2, **stamped, **(overrides or {})}
        args += [f"_{k.replace('.', '/')}:={_text(v)}" for k, v in given.items()]
        cmd = [sys.executable, "-m", "vinenav.ros.ros1_node", *args]
        driver = Driver(start_process(cmd, log_path), name, prefix, twist_stamped)
        try:
            driver.wait_ready()
        except BaseException:
            driver.close()
            raise
        return driver

    def bench_env(self) -> dict[str, str]:
        return dict(os.environ)  # the bench starts its own rosmaster


@contextmanager
def middleware(ros_home: str) -> Iterator[Middleware]:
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
        yield Middleware()
    finally:
        rospy.signal_shutdown("tests done")
        proc.terminate()
        proc.wait(timeout=10)
        log.close()
