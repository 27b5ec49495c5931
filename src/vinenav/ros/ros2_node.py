"""The ROS 2 node (rclpy): camera topics in, ``cmd_vel``, ``~/state``, telemetry and diagnostics
out; a ``~/enable`` switch (std_srvs/SetBool); a plain node or a managed (lifecycle) one.

Run it with ``ros2 run vinenav vinenav_node [--lifecycle]`` (a colcon workspace),
``vinenav_node`` (pip), ``python -m vinenav.ros.ros2_node [--lifecycle] [--ros-args
--params-file vinenav.yaml]`` or ``ros2 launch vinenav vinenav.launch.py [lifecycle:=true]``.
The topics are relative: ``-r __ns:=/robot`` moves them all under ``/robot`` (only
``/diagnostics`` stays global, as the aggregator expects). It only converts messages;
:class:`vinenav.ros.session.PlannerSession` decides and :mod:`vinenav.ros.messages` fills the
outgoing fields. SIGINT and SIGTERM publish a zero command before the node goes away (unless
it is disabled or inactive: then it publishes nothing).

With ``--lifecycle`` the node is a managed node (``rclpy.lifecycle``): parameters exist from
the start, topics, services and timers from ``configure``, commands only while ``active``;
``deactivate`` sends one zero and then silence, ``cleanup`` drops the planner.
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
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float32, String, UInt32
from std_srvs.srv import SetBool

from vinenav.errors import ConfigError
from vinenav.io.images import ImageFields
from vinenav.ros.messages import (
    FLOAT_TOPICS,
    command_messages,
    diagnostic_array,
    diagnostics,
    stamped_commands,
    telemetry_messages,
    twist_message,
)
from vinenav.ros.mount import mount_from_transform, yaw_of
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


def declare_parameters(node: Node) -> ParamState:
    """Every vinenav parameter on ``node``, and the state they give."""
    for spec in param_specs():
        try:
            node.declare_parameter(spec.name, spec.default, descriptor(spec))
        except InvalidParameterValueException:
            # Started with a value outside the range: declare it without one, so the node
            # comes up stopped with vinenav's reason and can be corrected live.
            node.declare_parameter(spec.name, spec.default, descriptor(spec, ranged=False))
    return ParamState({p.name: node.get_parameter(p.name).value for p in param_specs()})


class NodeIO:
    """What a running node has: the session, its publishers, subscriptions, the ``~/enable``
    service and the timers, made on ``node`` (a plain or a lifecycle node) and dropped by
    :meth:`destroy`. ``active`` False (a lifecycle node's inactive state): nothing goes out
    but diagnostics, and frames are not planned."""

    def __init__(self, node: Node, params: ParamState, active: bool = True) -> None:
        self.node = node
        self.active = active
        self.session = PlannerSession(params, time.monotonic(), self._log)
        cfg = params.config
        ros = cfg.ros
        cmd_type = TwistStamped if stamped_commands(ros) else Twist
        pub = node.create_publisher
        self._cmd_pub = pub(cmd_type, ros.cmd_topic, 10)
        self._state_pub = pub(String, ros.state_topic, 10)
        self._diag_pub = pub(DiagnosticArray, "/diagnostics", 10)
        self._debug_pub = pub(Image, ros.debug_image_topic, 2)
        self._telemetry: dict[str, Any] = {}
        if ros.publish_telemetry:
            self._telemetry = {t: pub(Float32, f"~/{t}", 10) for t in FLOAT_TOPICS}
            self._telemetry["source"] = pub(String, "~/source", 10)
            self._telemetry["row_end"] = pub(UInt32, "~/row_end", 10)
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
        sub = node.create_subscription
        self._subs = []
        self._odom_sub: Any = None
        if ros.block_follow:
            from nav_msgs.msg import Odometry

            # Made first: rclpy runs a wake's ready callbacks in creation order, so odometry
            # that came with a frame pair is taken before the pair is planned on it.
            self._odom_sub = sub(Odometry, ros.odom_topic, self._on_odometry, 10)
            self._subs.append(self._odom_sub)
            self._block_pub = pub(String, "~/block_state", 10)
        if ros.use_camera_info:
            # camera_info is published reliable by realsense-ros: best effort matches both.
            # Before the images, for the same reason as the odometry.
            self._subs.append(sub(CameraInfo, ros.camera_info_topic, self._on_camera_info, qos))
        self._subs += [
            sub(Image, ros.depth_topic, self._on_depth, qos),
            sub(Image, ros.color_topic, self._on_color, qos),
        ]
        self._enable = node.create_service(SetBool, "~/enable", self._on_enable)
        # Steady clock: with use_sim_time and a paused bag, a ROS-time timer would never fire.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timers = [
            node.create_timer(ros.watchdog_period_s, self._on_watchdog, clock=steady),
            node.create_timer(ros.diagnostics_period_s, self._on_diagnostics, clock=steady),
        ]
        self._tf = _TfMount(node, ros.mount_tf_frame) if ros.mount_tf_frame else None
        node.get_logger().info(
            f"listening to {ros.depth_topic} and {ros.color_topic}; commands on {ros.cmd_topic} "
            f"({ros.cmd_type}), mode {cfg.planner.planner.mode}, "
            f"{'enabled' if self.session.enabled else 'disabled until ~/enable'}"
        )

    def destroy(self) -> None:
        n = self.node
        for t in self._timers:
            n.destroy_timer(t)
        for s in self._subs:
            n.destroy_subscription(s)
        n.destroy_service(self._enable)
        for p in (self._cmd_pub, self._state_pub, self._diag_pub, self._debug_pub):
            n.destroy_publisher(p)
        for p in self._telemetry.values():
            n.destroy_publisher(p)
        if hasattr(self, "_block_pub"):
            n.destroy_publisher(self._block_pub)

    # -- callbacks -------------------------------------------------------------------------

    def _on_depth(self, msg: Image) -> None:
        if self.active:
            if self._tf is not None:
                self._tf.update(self.session, msg.header.frame_id)
            self._take_odometry()
            self.publish(self.session.on_image("depth", _fields(msg), time.monotonic()))

    def _on_color(self, msg: Image) -> None:
        if self.active:
            self._take_odometry()
            self.publish(self.session.on_image("color", _fields(msg), time.monotonic()))

    def _take_odometry(self) -> None:
        """Odometry that has arrived but whose callback has not run yet (the executor's wake
        may have begun before it came): taken now, so a pair is planned on the newest."""
        s = self._odom_sub
        if s is None:
            return
        with s.handle:
            while (got := s.handle.take_message(s.msg_type, s.raw)) is not None:
                self._on_odometry(got[0])

    def _on_camera_info(self, msg: CameraInfo) -> None:
        self.session.on_camera_info(msg)

    def _on_odometry(self, msg: Any) -> None:
        p = msg.pose.pose
        q = p.orientation
        self.session.on_odometry(p.position.x, p.position.y, yaw_of((q.x, q.y, q.z, q.w)))

    def _on_watchdog(self) -> None:
        if self.active:
            self.publish(self.session.tick(time.monotonic()))

    def _on_enable(self, request: Any, response: Any) -> Any:
        out, message = self.session.set_enabled(bool(request.data), time.monotonic())
        if self.active:
            self.publish(out)
        response.success, response.message = True, message
        return response

    def _on_diagnostics(self) -> None:
        # The full name: two robots' nodes both report on the global /diagnostics.
        health = self.session.health(time.monotonic())
        if not self.active:
            health = type(health)(0, "inactive (lifecycle)", health.values)
        d = diagnostics(health, self.node.get_fully_qualified_name())
        arr = diagnostic_array(d, DiagnosticArray, DiagnosticStatus, KeyValue, bytes([d.level]))
        arr.header.stamp = self.node.get_clock().now().to_msg()
        self._diag_pub.publish(arr)

    # -- output ----------------------------------------------------------------------------

    def publish(self, out: Output | None) -> None:
        if out is None:
            return
        m = command_messages(out, self.session.config.ros)
        self._state_pub.publish(String(data=m.state))
        if not m.drive:  # disabled: the state says so, nothing else goes out
            return
        msg, header = twist_message(m, Twist, TwistStamped)
        if header is not None:
            self._stamp(header, m.stamp)
        self._cmd_pub.publish(msg)
        if m.telemetry is not None and self._telemetry:
            for key, msg in telemetry_messages(m.telemetry, Float32, String, UInt32):
                self._telemetry[key].publish(msg)
        if m.block is not None:
            self._block_pub.publish(String(data=m.block))
        if m.debug is not None:
            f = m.debug
            img = Image(height=f.height, width=f.width, encoding=f.encoding, step=f.step)
            img.data = f.data
            self._stamp(img.header, m.stamp)
            self._debug_pub.publish(img)

    def _stamp(self, header: Any, stamp: tuple[int, int] | None) -> None:
        if stamp is None:
            header.stamp = self.node.get_clock().now().to_msg()
        else:
            header.stamp.sec, header.stamp.nanosec = stamp

    def publish_stop(self, reason: str) -> None:
        out = self.session.stop(reason)
        if self.active:
            self.publish(out)

    def _log(self, level: str, text: str) -> None:
        # One call site per severity: rclpy refuses a call site whose severity changes.
        log = self.node.get_logger()
        if level == "error":
            log.error(text)
        elif level == "warn":
            log.warning(text)
        elif level == "info":
            log.info(text)
        else:
            log.debug(text)


class _TfMount:
    """The camera mount from TF (``ros.mount_tf_frame`` -> the depth frame), where tf2_ros
    imports (apt ROS; it has no PyPI wheel, so this path is not tested here). Looked up until
    found, then kept: a camera does not move on the robot."""

    def __init__(self, node: Node, ground_frame: str) -> None:
        self.node, self.ground_frame, self.done = node, ground_frame, False
        try:
            import tf2_ros
        except ImportError:
            node.get_logger().warning(
                f"ros.mount_tf_frame is '{ground_frame}' but tf2_ros does not import: "
                "the mount comes from camera.mount and the ground-plane estimate"
            )
            self.done = True
            return
        self.buffer = tf2_ros.Buffer()
        self.listener = tf2_ros.TransformListener(self.buffer, node)

    def update(self, session: PlannerSession, camera_frame: str) -> None:
        if self.done or not camera_frame:
            return
        from rclpy.time import Time

        try:
            tf = self.buffer.lookup_transform(self.ground_frame, camera_frame, Time())
        except Exception:  # noqa: BLE001 - not there yet: keep the parameters, try again
            return
        t, q = tf.transform.translation, tf.transform.rotation
        where = f"{self.ground_frame} -> {camera_frame}"
        self.done = True
        try:
            mount = mount_from_transform((t.x, t.y, t.z), (q.x, q.y, q.z, q.w))
        except (ConfigError, ValueError) as exc:
            self.node.get_logger().error(f"TF {where} is no camera mount ({exc}): parameters kept")
            return
        session.use_mount(mount, where)


class VinenavNode(Node):
    """The plain node: running (and, with ``ros.start_enabled``, driving) from start-up."""

    def __init__(self, name: str = NODE_NAME) -> None:
        super().__init__(name)
        self.io = NodeIO(self, declare_parameters(self))
        self.session = self.io.session
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        reason = self.session.apply_params({p.name: p.value for p in params})
        if reason is not None:
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def publish_stop(self, reason: str) -> None:
        self.io.publish_stop(reason)


class VinenavLifecycleNode(LifecycleNode):
    """The managed node: unconfigured (parameters only) -> configure (topics, planner,
    inactive: nothing published but diagnostics) -> activate (drives, within the ``~/enable``
    switch) -> deactivate (one zero, then silence) -> cleanup (back to unconfigured)."""

    def __init__(self, name: str = NODE_NAME) -> None:
        super().__init__(name)
        #: the parameters while unconfigured (changes are validated against them)
        self.pending = declare_parameters(self)
        self.io: NodeIO | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        if self.io is not None:
            reason = self.io.session.apply_params(changes)
        else:
            ours = {k: v for k, v in changes.items() if k in self.pending.flat}
            reason = self.pending.propose(ours) if ours else None
        if reason is not None:
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        params = ParamState({p.name: self.get_parameter(p.name).value for p in param_specs()})
        self.io = NodeIO(self, params, active=False)
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        assert self.io is not None
        self.io.session.watchdog.paired(time.monotonic())  # frames are due from now
        self.io.session.watchdog.expired = False
        self.io.active = True
        self.get_logger().info("activated")
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        assert self.io is not None
        self.io.publish_stop("deactivated (lifecycle)")
        self.io.active = False
        self.io.session.reset_planner()
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._drop()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.io is not None:
            self.io.publish_stop("shutdown (lifecycle)")
        self._drop()
        return TransitionCallbackReturn.SUCCESS

    def _drop(self) -> None:
        if self.io is not None:
            self.pending = self.io.session.params
            self.io.destroy()
            self.io = None

    def publish_stop(self, reason: str) -> None:
        if self.io is not None:
            self.io.publish_stop(reason)


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv if argv is None else argv)
    lifecycle = "--lifecycle" in remove_ros_args(args)[1:]
    # Our own signal handling: rclpy's would shut the context down before the last
    # zero command could be sent.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stopping: list[str] = []

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        stopping.append(signal.Signals(signum).name)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node: VinenavNode | VinenavLifecycleNode = (
        VinenavLifecycleNode() if lifecycle else VinenavNode()
    )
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
