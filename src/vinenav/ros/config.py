"""Settings of the ROS nodes (topics, message types, pairing, watchdog), apart from the planner's.

Loaded with :func:`vinenav.config.from_mapping` like every vinenav configuration; the
nodes expose them as parameters under ``ros.`` next to the planner's own sections.

Topic defaults are relative, so ``-r __ns:=/j100_0001`` (ROS 2), ``__ns:=`` (ROS 1) or a
launch file's namespace puts every topic of the node under it; ``~/state`` is private
(under the node's name). The ROS 1 node starts from :data:`ROS1_DEFAULTS` instead: the ROS 1
RealSense driver's topic names, ROS 1's private-name syntax and a plain Twist, as a Jackal's
``jackal_velocity_controller`` takes.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from vinenav.config import spec

#: Fields that need a new subscription, publisher or timer: set at start-up, refused later.
STARTUP_ONLY: frozenset[str] = frozenset(
    {
        "depth_topic",
        "color_topic",
        "cmd_topic",
        "cmd_type",
        "state_topic",
        "debug_image_topic",
        "queue_size",
        "image_reliability",
        "watchdog_period_s",
        "diagnostics_period_s",
        "param_poll_s",
        "start_enabled",
        "camera_info_topic",
        "use_camera_info",
        "mount_tf_frame",
        "publish_telemetry",
        "block_follow",
        "odom_topic",
    }
)


@dataclass(frozen=True)
class RosConfig:
    """What the ROS 1 and ROS 2 nodes need besides :class:`vinenav.core.settings.VinenavConfig`."""

    start_enabled: bool = spec(
        True,
        "drive from start-up; false: publish nothing on cmd_topic until ~/enable (SetBool) "
        "says so (a global planner hands the row over)",
    )
    depth_topic: str = spec(
        "camera/camera/aligned_depth_to_color/image_raw",
        "depth image topic (16UC1 millimetres; 32FC1 metres also accepted)",
    )
    color_topic: str = spec(
        "camera/camera/color/image_raw", "colour image topic (rgb8, bgr8, rgba8 or bgra8)"
    )
    camera_info_topic: str = spec(
        "camera/camera/aligned_depth_to_color/camera_info",
        "sensor_msgs/CameraInfo of the depth stream the node plans on (its K and size, "
        "scaled to the frame size); until one arrives, camera.color / camera.depth",
    )
    use_camera_info: bool = spec(
        True, "take the intrinsics from camera_info_topic (false: the camera.* parameters)"
    )
    mount_tf_frame: str = spec(
        "",
        "ROS 2 with tf2_ros only: the ground-level frame (e.g. base_footprint) whose TF to the "
        "depth frame gives camera.mount; empty: the parameters and the ground-plane estimate",
    )
    block_follow: bool = spec(
        False,
        "drive the whole block (vinenav.core.block: rows, headland turns, the block section) on "
        "odom_topic; ~/enable true starts a block from its first row",
    )
    odom_topic: str = spec("odom", "nav_msgs/Odometry of the wheels (block_follow only)")
    cmd_topic: str = spec(
        "cmd_vel", "velocity command topic (point it at a twist_mux / collision_monitor input)"
    )
    cmd_type: str = spec(
        "twist_stamped",
        "message type on cmd_topic: geometry_msgs TwistStamped or Twist",
        choices=("twist_stamped", "twist"),
    )
    base_frame: str = spec("base_link", "frame_id of TwistStamped commands")
    state_topic: str = spec(
        "~/state", "std_msgs/String with JSON: source, d, reason, probabilities"
    )
    debug_image_topic: str = spec("~/debug_image", "rgb8 image with the window drawn")
    publish_telemetry: bool = spec(
        True,
        "typed topics per frame: ~/lateral_offset_m, ~/heading_error_rad, ~/confidence "
        "(std_msgs/Float32), ~/source (std_msgs/String); ~/row_end (std_msgs/UInt32)",
    )
    publish_debug_image: bool = spec(False, "publish the debug image (costs a copy per frame)")
    queue_size: int = spec(5, "subscription queue depth (sensor-data QoS keeps the last N)", ge=1)
    image_reliability: str = spec(
        "best_effort",
        "ROS 2 only: image subscriptions' reliability (sensor-data QoS is best_effort; see "
        "fastdds_large_images.xml for full-size frames)",
        choices=("best_effort", "reliable"),
    )
    pair_slop_s: float = spec(
        0.02,
        "depth and colour frames pair when their stamps differ by at most this",
        gt=0.0,
        le=1.0,
    )
    watchdog_timeout_s: float = spec(
        0.5, "zero velocity when the newest frames are older than this", gt=0.0, le=10.0
    )
    watchdog_period_s: float = spec(0.1, "how often the watchdog checks", gt=0.0, le=1.0)
    diagnostics_period_s: float = spec(1.0, "how often diagnostics are published", gt=0.0)
    param_poll_s: float = spec(
        1.0, "ROS 1 only: how often the parameter server is read for changes", gt=0.0
    )


#: The ROS 1 node's defaults: realsense2_camera (ROS 1) names its aligned stream
#: ``/camera/aligned_depth_to_color/image_raw``; ROS 1 writes private names ``~name``
#: (``~/name`` would resolve to the global ``/name``); ROS 1 robots (Jackal, Husky) take Twist.
ROS1_DEFAULTS: RosConfig = replace(
    RosConfig(),
    depth_topic="camera/aligned_depth_to_color/image_raw",
    color_topic="camera/color/image_raw",
    camera_info_topic="camera/aligned_depth_to_color/camera_info",
    cmd_type="twist",
    state_topic="~state",
    debug_image_topic="~debug_image",
)
