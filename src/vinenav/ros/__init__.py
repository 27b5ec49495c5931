"""ROS 1 and ROS 2 nodes around a ROS-free session; rclpy/rospy load only with a node."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vinenav._lazy import attach

if TYPE_CHECKING:
    from vinenav.ros.config import RosConfig
    from vinenav.ros.params import NodeConfig, load_params_file
    from vinenav.ros.session import PlannerSession
    from vinenav.ros.watchdog import Watchdog

__all__ = [
    "NodeConfig",
    "PlannerSession",
    "RosConfig",
    "Watchdog",
    "load_params_file",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        "PlannerSession": "vinenav.ros.session",
        "NodeConfig": "vinenav.ros.params",
        "load_params_file": "vinenav.ros.params",
        "RosConfig": "vinenav.ros.config",
        "Watchdog": "vinenav.ros.watchdog",
    },
)
