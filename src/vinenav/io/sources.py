"""A common frame source: depth + colour pairs, from a bag, a RealSense or the simulator.

A source yields :class:`Frame` objects. A frame that could not be decoded still comes
out, with ``error`` set, so the caller stops the robot with that reason instead of
silently skipping time. Closed-loop sources (the simulator) take the planner's command
back through :meth:`FrameSource.feedback`. Recordings pair their two streams with
:class:`vinenav.io.pairing.Pairer`, the ROS nodes' pairer.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from vinenav.core.camera import Intrinsics
from vinenav.core.types import Command


@dataclass(frozen=True)
class Frame:
    """One paired RGB-D frame (or the reason there is none at ``stamp_s``)."""

    stamp_s: float
    depth: np.ndarray | None  # HxW uint16 millimetres
    rgb: np.ndarray | None  # HxWx3 uint8, RGB order
    error: str = ""
    info: dict[str, object] = field(default_factory=dict)  # ground truth (simulator), if any
    #: The depth frame's intrinsics as the recording or camera gives them (camera_info, the
    #: RealSense stream); None: the planner uses the configured ones and logs which.
    intrinsics: Intrinsics | None = None
    #: Wheel odometry's pose (x m, y m, yaw rad) at the frame, when the source has it
    #: (whole-block driving needs it: :class:`vinenav.core.block.BlockFollower`).
    odom: tuple[float, float, float] | None = None

    @property
    def ok(self) -> bool:
        return not self.error and self.depth is not None and self.rgb is not None


class FrameSource(Protocol):
    """Anything that yields frames; ``feedback`` lets closed-loop sources act on commands."""

    def __iter__(self) -> Iterator[Frame]: ...

    def feedback(self, command: Command) -> None: ...

    def close(self) -> None: ...
