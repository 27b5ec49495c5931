"""The robot's decision, numpy/OpenCV only: the depth window, the control law, lane
centring, the obstacle stop, the shaper and the dual-layer planner."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vinenav._lazy import attach

if TYPE_CHECKING:
    from vinenav.core.camera import CameraConfig, Intrinsics
    from vinenav.core.control import class_command, control_law
    from vinenav.core.detector import detect_window
    from vinenav.core.lane import LaneEstimate, centring_rad_s, estimate_lane
    from vinenav.core.obstacle import check_obstacle
    from vinenav.core.planner import Planner
    from vinenav.core.settings import (
        CnnControlConfig,
        ControlConfig,
        DetectorConfig,
        LaneConfig,
        ObstacleConfig,
        PlannerConfig,
        VinenavConfig,
    )
    from vinenav.core.shaping import CommandShaper
    from vinenav.core.types import LABELS, Classifier, Command, Detection, Source, Window
    from vinenav.errors import FrameError

__all__ = [
    "CameraConfig",
    "Classifier",
    "CnnControlConfig",
    "Command",
    "CommandShaper",
    "ControlConfig",
    "Detection",
    "DetectorConfig",
    "FrameError",
    "Intrinsics",
    "LABELS",
    "LaneConfig",
    "LaneEstimate",
    "ObstacleConfig",
    "Planner",
    "PlannerConfig",
    "Source",
    "VinenavConfig",
    "Window",
    "centring_rad_s",
    "check_obstacle",
    "class_command",
    "control_law",
    "detect_window",
    "estimate_lane",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        "Planner": "vinenav.core.planner",
        "LABELS": "vinenav.core.types",
        "Classifier": "vinenav.core.types",
        "Command": "vinenav.core.types",
        "Detection": "vinenav.core.types",
        "Source": "vinenav.core.types",
        "Window": "vinenav.core.types",
        "CameraConfig": "vinenav.core.camera",
        "CnnControlConfig": "vinenav.core.settings",
        "ControlConfig": "vinenav.core.settings",
        "DetectorConfig": "vinenav.core.settings",
        "Intrinsics": "vinenav.core.camera",
        "LaneConfig": "vinenav.core.settings",
        "ObstacleConfig": "vinenav.core.settings",
        "PlannerConfig": "vinenav.core.settings",
        "VinenavConfig": "vinenav.core.settings",
        "detect_window": "vinenav.core.detector",
        "class_command": "vinenav.core.control",
        "control_law": "vinenav.core.control",
        "LaneEstimate": "vinenav.core.lane",
        "centring_rad_s": "vinenav.core.lane",
        "estimate_lane": "vinenav.core.lane",
        "check_obstacle": "vinenav.core.obstacle",
        "CommandShaper": "vinenav.core.shaping",
        "FrameError": "vinenav.errors",
    },
)
