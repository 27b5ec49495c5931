"""The ROS 1 node (rospy, the paper's platform): the same topics and behaviour as the ROS 2 one.

Run it with ``vinenav_node_ros1 [--params-file vinenav_ros1.yaml] [remaps]`` (or
``python -m vinenav.ros.ros1_node``; the ROS 2 parameter file works too, its topic names
included) or ``roslaunch`` with ``ros/launch/vinenav_ros1.launch``. Its defaults are ROS 1's
(:data:`vinenav.ros.config.ROS1_DEFAULTS`): ``camera/aligned_depth_to_color/image_raw``,
``camera/color/image_raw``, Twist on ``cmd_vel``, ``~state``. Parameters live in the
node's private namespace (``~control/max_linear_m_s``); the node reads them every
``ros.param_poll_s`` seconds, so ``rosparam set`` changes them at run time, and puts a
refused value back with the reason in the log. SIGINT and SIGTERM publish a zero command
before the node goes away.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any

import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist, TwistStamped
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float32, String, UInt32
from std_srvs.srv import SetBool, SetBoolResponse

from vinenav.config import ConfigError
from vinenav.io.images import ImageFields
from vinenav.ros.config import ROS1_DEFAULTS
from vinenav.ros.messages import (
    FLOAT_TOPICS,
    command_messages,
    diagnostic_array,
    diagnostics,
    stamped_commands,
    telemetry_messages,
    twist_message,
)
from vinenav.ros.mount import yaw_of
from vinenav.ros.params import (
    NODE_NAME,
    ROS1_CONFIG,
    ParamState,
    flatten_tree,
    load_params_file,
    nest,
    param_specs,
)
from vinenav.ros.session import Output, PlannerSession


def _fields(msg: Image) -> ImageFields:
    return ImageFields.of(msg, msg.header.stamp.to_sec())


class Ros1Node:
    """rospy adapter around :class:`PlannerSession` (rospy calls back from several threads)."""

    def __init__(self, params_file: str | None = None) -> None:
        self._lock = threading.RLock()
        # Priority: the server (`_key:=value` arguments, rosparam) > the file > the defaults.
        defaults = {s.name: s.default for s in param_specs(ROS1_CONFIG)}
        from_file: dict[str, Any] = {}
        file_error = None
        if params_file:
            try:
                tree = load_params_file(params_file, rospy.get_name().lstrip("/"))
                from_file = flatten_tree(tree)
            except ConfigError as exc:  # stay up, stopped, and say why
                file_error = str(exc)
        given = {**from_file, **flatten_tree(rospy.get_param("~", {}))}
        self._warn_unknown(given, defaults)
        params = ParamState(
            {**defaults, **{k: v for k, v in given.items() if k in defaults}}, ROS1_DEFAULTS
        )
        # Publish the full set, so `rosparam get ~` shows every setting and its value.
        rospy.set_param("~", nest(params.flat))
        self.session = PlannerSession(params, time.monotonic(), self._log, config_error=file_error)
        cfg = params.config
        ros = cfg.ros
        cmd_cls = TwistStamped if stamped_commands(ros) else Twist
        self._cmd_pub = rospy.Publisher(ros.cmd_topic, cmd_cls, queue_size=10)
        self._state_pub = rospy.Publisher(ros.state_topic, String, queue_size=10)
        self._diag_pub = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=10)
        self._debug_pub = rospy.Publisher(ros.debug_image_topic, Image, queue_size=2)
        self._telemetry: dict[str, Any] = {}
        if ros.publish_telemetry:
            self._telemetry = {
                t: rospy.Publisher(f"~{t}", Float32, queue_size=10) for t in FLOAT_TOPICS
            }
            self._telemetry["source"] = rospy.Publisher("~source", String, queue_size=10)
            self._telemetry["row_end"] = rospy.Publisher("~row_end", UInt32, queue_size=10)
        sub = {"queue_size": ros.queue_size, "buff_size": 1 << 24, "tcp_nodelay": True}
        self._subs = [
            rospy.Subscriber(ros.depth_topic, Image, self._on_image, "depth", **sub),
            rospy.Subscriber(ros.color_topic, Image, self._on_image, "color", **sub),
        ]
        if ros.use_camera_info:
            self._subs.append(
                rospy.Subscriber(ros.camera_info_topic, CameraInfo, self._on_camera_info)
            )
        if ros.block_follow:
            from nav_msgs.msg import Odometry

            self._subs.append(rospy.Subscriber(ros.odom_topic, Odometry, self._on_odometry))
            self._block_pub = rospy.Publisher("~block_state", String, queue_size=10)
        self._enable = rospy.Service("~enable", SetBool, self._on_enable)
        # Wall-clock threads, not rospy.Timer: with /use_sim_time and a paused bag, ROS time
        # stands still and the watchdog would never fire.
        self._closed = threading.Event()
        self._threads = [
            threading.Thread(target=self._every, args=(p, f), daemon=True)
            for p, f in (
                (ros.watchdog_period_s, self._on_watchdog),
                (ros.diagnostics_period_s, self._on_diagnostics),
                (ros.param_poll_s, self._on_param_poll),
            )
        ]
        for t in self._threads:
            t.start()
        rospy.loginfo(
            f"listening to {ros.depth_topic} and {ros.color_topic}; commands on {ros.cmd_topic} "
            f"({ros.cmd_type}), mode {cfg.planner.planner.mode}"
        )

    def _every(self, period_s: float, fn: Callable[[], None]) -> None:
        while not self._closed.wait(period_s) and not rospy.is_shutdown():
            try:
                fn()
            except Exception as exc:  # noqa: BLE001 - keep the watchdog alive whatever happens
                rospy.logerr_throttle(5.0, f"{fn.__name__}: {exc!r}")

    def close(self) -> None:
        self._closed.set()

    # -- callbacks -------------------------------------------------------------------------

    def _on_image(self, msg: Image, stream: str) -> None:
        with self._lock:
            self._publish(self.session.on_image(stream, _fields(msg), time.monotonic()))  # type: ignore[arg-type]

    def _on_camera_info(self, msg: CameraInfo) -> None:
        with self._lock:
            self.session.on_camera_info(msg)

    def _on_enable(self, request: Any) -> Any:
        with self._lock:
            out, message = self.session.set_enabled(bool(request.data), time.monotonic())
            self._publish(out)
        return SetBoolResponse(success=True, message=message)

    def _on_odometry(self, msg: Any) -> None:
        p = msg.pose.pose
        q = p.orientation
        with self._lock:
            self.session.on_odometry(p.position.x, p.position.y, yaw_of((q.x, q.y, q.z, q.w)))

    def _on_watchdog(self) -> None:
        with self._lock:
            self._publish(self.session.tick(time.monotonic()))

    def _on_param_poll(self) -> None:
        try:
            given = flatten_tree(rospy.get_param("~", {}))
        except Exception as exc:  # noqa: BLE001 - the master may be gone; keep the loop alive
            rospy.logwarn_throttle(10.0, f"cannot read parameters: {exc}")
            return
        with self._lock:
            current = self.session.params.flat
            changes = {k: v for k, v in given.items() if k in current and v != current[k]}
            if changes and self.session.apply_params(changes) is not None:
                for name in changes:  # put the accepted value back on the server
                    rospy.set_param("~" + name.replace(".", "/"), current[name])

    def _on_diagnostics(self) -> None:
        with self._lock:
            d = diagnostics(self.session.health(time.monotonic()), rospy.get_name())
        arr = diagnostic_array(d, DiagnosticArray, DiagnosticStatus, KeyValue, d.level)
        arr.header.stamp = rospy.Time.now()
        self._diag_pub.publish(arr)

    # -- output ----------------------------------------------------------------------------

    def _publish(self, out: Output | None) -> None:
        if out is None:
            return
        m = command_messages(out, self.session.config.ros)
        # (sec, nanosec) from split_stamp, which rounds: rospy.Time.from_sec truncates
        # 2000.1 to 2000.099999999
        stamp = rospy.Time.now() if m.stamp is None else rospy.Time(*m.stamp)
        self._state_pub.publish(String(data=m.state))
        if not m.drive:  # disabled: the state says so, nothing else goes out
            return
        msg, header = twist_message(m, Twist, TwistStamped)
        if header is not None:
            header.stamp = stamp
        self._cmd_pub.publish(msg)
        if m.telemetry is not None and self._telemetry:
            for key, msg in telemetry_messages(m.telemetry, Float32, String, UInt32):
                self._telemetry[key].publish(msg)
        if m.block is not None:
            self._block_pub.publish(String(data=m.block))
        if m.debug is not None:
            f = m.debug
            img = Image(
                height=f.height, width=f.width, encoding=f.encoding, step=f.step, data=f.data
            )
            img.header.stamp = stamp
            self._debug_pub.publish(img)

    def publish_stop(self, reason: str) -> None:
        with self._lock:
            self._publish(self.session.stop(reason))

    @staticmethod
    def _warn_unknown(given: dict[str, Any], known: dict[str, Any]) -> None:
        unknown = sorted(set(given) - set(known))
        if unknown:
            rospy.logwarn(f"ignoring unknown parameters: {', '.join(unknown)}")

    @staticmethod
    def _log(level: str, text: str) -> None:
        {
            "debug": rospy.logdebug,
            "info": rospy.loginfo,
            "warn": rospy.logwarn,
            "error": rospy.logerr,
        }[level](text)


def main(argv: Sequence[str] | None = None) -> int:
    args = rospy.myargv(list(sys.argv if argv is None else argv))
    parser = argparse.ArgumentParser(
        prog="vinenav.ros.ros1_node", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--params-file", help="parameter YAML (ROS 2 layout or plain)")
    opts = parser.parse_args(args[1:])
    # Our own signal handling: rospy's would close the publishers before the last zero.
    rospy.init_node(NODE_NAME, disable_signals=True)
    stopping: list[str] = []

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        stopping.append(signal.Signals(signum).name)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = Ros1Node(opts.params_file)
    while not stopping and not rospy.is_shutdown():
        time.sleep(0.05)
    reason = f"shutdown ({stopping[0] if stopping else 'rospy shut down'})"
    node.close()
    node.publish_stop(reason)
    time.sleep(0.3)  # the publisher's thread sends the zero before the sockets close
    rospy.signal_shutdown(reason)
    return 0


if __name__ == "__main__":
    sys.exit(main())
