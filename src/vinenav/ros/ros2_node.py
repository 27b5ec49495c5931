"""The ROS 2 node (rclpy): camera topics in, ``cmd_vel``, ``~/state`` and diagnostics out.

Run it with ``ros2 run vinenav vinenav_node`` (a colcon workspace), ``vinenav_node`` (pip),
``python -m vinenav.ros.ros2_node [--ros-args --params-file vinenav.yaml]`` or
``ros2 launch vinenav vinenav.launch.py``. The topics are relative: ``-r __ns:=/robot``
moves them all under ``/robot`` (only ``/diagnostics`` stays global, as the aggregator
expects). It only converts messages; :class:`vinenav.ros.session.PlannerSession` decides
and :mod:`vinenav.ros.messages` fills the outgoing fields. SIGINT and SIGTERM publish a zero
command before the node goes away.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import time
from collections.abc import Sequence
from types import FrameType
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist, TwistStamped
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import Image
from std_msgs.msg import String

from vinenav.io.images import ImageFields
from vinenav.ros.messages import (
    command_messages,
    diagnostic_array,
    diagnostics,
    stamped_commands,
    twist_message,
)
from vinenav.ros.params import NODE_NAME, ParamSpec, ParamState, param_specs
from vinenav.ros.session import Output, PlannerSession


def _fields(msg: Image) -> ImageFields:
    return ImageFields.of(msg, msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)


def descriptor(spec: ParamSpec, ranged: bool = True) -> ParameterDescriptor:
    """The parameter's descriptor; with ``ranged``, the spec's bounds as a FloatingPointRange
    or IntegerRange (sliders in rqt_reconfigure / Foxglove; rclpy refuses values outside)."""
    d = ParameterDescriptor(
        description=spec.description,
        additional_constraints=spec.constraints,
        read_only=spec.read_only,
        # Types are checked by vinenav's loader, which accepts 1 for 1.0 and names the key
        # and limit in its message.
        dynamic_typing=True,
    )
    if ranged and spec.bounds is not None:
        low, high = spec.bounds
        if spec.kind is float:
            # step 0: continuous. An open bound (gt/lt) is the range's edge; vinenav's
            # validator refuses the edge itself with its reason.
            d.floating_point_range = [FloatingPointRange(from_value=low, to_value=high, step=0.0)]
        else:
            d.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
    return d


class VinenavNode(Node):
    """rclpy adapter around :class:`PlannerSession`."""

    def __init__(self, name: str = NODE_NAME) -> None:
        super().__init__(name)
        for spec in param_specs():
            try:
                self.declare_parameter(spec.name, spec.default, descriptor(spec))
            except InvalidParameterValueException:
                # Started with a value outside the range: declare it without one, so the node
                # comes up stopped with vinenav's reason and can be corrected live.
                self.declare_parameter(spec.name, spec.default, descriptor(spec, ranged=False))
        params = ParamState({p.name: self.get_parameter(p.name).value for p in param_specs()})
        self.session = PlannerSession(params, time.monotonic(), self._log)
        cfg = params.config
        ros = cfg.ros
        cmd_type = TwistStamped if stamped_commands(ros) else Twist
        self._cmd_pub = self.create_publisher(cmd_type, ros.cmd_topic, 10)
        self._state_pub = self.create_publisher(String, ros.state_topic, 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._debug_pub = self.create_publisher(Image, ros.debug_image_topic, 2)
        reliability = (
            ReliabilityPolicy.RELIABLE
            if ros.image_reliability == "reliable"
            else qos_profile_sensor_data.reliability
        )
        qos = QoSProfile(
            history=qos_profile_sensor_data.history,
            depth=ros.queue_size,
            reliability=reliability,
            durability=qos_profile_sensor_data.durability,
        )
        self.create_subscription(Image, ros.depth_topic, self._on_depth, qos)
        self.create_subscription(Image, ros.color_topic, self._on_color, qos)
        # Steady clock: with use_sim_time and a paused bag, a ROS-time timer would never fire.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(ros.watchdog_period_s, self._on_watchdog, clock=steady)
        self.create_timer(ros.diagnostics_period_s, self._on_diagnostics, clock=steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f"listening to {ros.depth_topic} and {ros.color_topic}; commands on {ros.cmd_topic} "
            f"({ros.cmd_type}), mode {cfg.planner.planner.mode}"
        )

    # -- callbacks -------------------------------------------------------------------------

    def _on_depth(self, msg: Image) -> None:
        self._publish(self.session.on_image("depth", _fields(msg), time.monotonic()))

    def _on_color(self, msg: Image) -> None:
        self._publish(self.session.on_image("color", _fields(msg), time.monotonic()))

    def _on_watchdog(self) -> None:
        self._publish(self.session.tick(time.monotonic()))

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        reason = self.session.apply_params({p.name: p.value for p in params})
        if reason is not None:
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _on_diagnostics(self) -> None:
        # The full name: two robots' nodes both report on the global /diagnostics.
        d = diagnostics(self.session.health(time.monotonic()), self.get_fully_qualified_name())
        arr = diagnostic_array(d, DiagnosticArray, DiagnosticStatus, KeyValue, bytes([d.level]))
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)

    # -- output ----------------------------------------------------------------------------

    def _publish(self, out: Output | None) -> None:
        if out is None:
            return
        m = command_messages(out, self.session.config.ros)
        msg, header = twist_message(m, Twist, TwistStamped)
        if header is not None:
            self._stamp(header, m.stamp)
        self._cmd_pub.publish(msg)
        self._state_pub.publish(String(data=m.state))
        if m.debug is not None:
            f = m.debug
            img = Image(height=f.height, width=f.width, encoding=f.encoding, step=f.step)
            img.data = f.data
            self._stamp(img.header, m.stamp)
            self._debug_pub.publish(img)

    def _stamp(self, header: Any, stamp: tuple[int, int] | None) -> None:
        if stamp is None:
            header.stamp = self.get_clock().now().to_msg()
        else:
            header.stamp.sec, header.stamp.nanosec = stamp

    def publish_stop(self, reason: str) -> None:
        self._publish(self.session.stop(reason))

    def _log(self, level: str, text: str) -> None:
        # One call site per severity: rclpy refuses a call site whose severity changes.
        log = self.get_logger()
        if level == "error":
            log.error(text)
        elif level == "warn":
            log.warning(text)
        elif level == "info":
            log.info(text)
        else:
            log.debug(text)


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv if argv is None else argv)
    # Our own signal handling: rclpy's would shut the context down before the last
    # zero command could be sent.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stopping: list[str] = []

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        stopping.append(signal.Signals(signum).name)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = VinenavNode()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stopping and rclpy.ok():
            try:
                executor.spin_once(timeout_sec=0.05)
            except Exception as exc:  # noqa: BLE001 - a failing callback must not end the node
                node.get_logger().error(f"callback failed: {exc!r}")
                node.publish_stop(f"callback failed: {exc!r}")
    finally:
        with contextlib.suppress(Exception):  # the context may already be gone
            node.publish_stop(f"shutdown ({stopping[0] if stopping else 'context closed'})")
        # Give the middleware a moment to deliver the last zero to every subscriber.
        end = time.monotonic() + 0.3
        while time.monotonic() < end and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
