"""A differential-drive robot: velocity commands with latency and limits, exact arcs."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from vinenav.sim.config import RobotConfig


@dataclass(frozen=True)
class Pose2D:
    x: float
    y: float
    yaw: float


def integrate(pose: Pose2D, linear: float, angular: float, dt: float) -> Pose2D:
    """Drive (linear, angular) for dt seconds along the exact circular arc."""
    if abs(angular) < 1e-9:
        return Pose2D(
            pose.x + linear * dt * math.cos(pose.yaw),
            pose.y + linear * dt * math.sin(pose.yaw),
            pose.yaw,
        )
    yaw1 = pose.yaw + angular * dt
    r = linear / angular
    return Pose2D(
        pose.x + r * (math.sin(yaw1) - math.sin(pose.yaw)),
        pose.y - r * (math.cos(yaw1) - math.cos(pose.yaw)),
        math.atan2(math.sin(yaw1), math.cos(yaw1)),
    )


class DiffDrive:
    """The robot's state; commands take effect ``latency_s`` after they are sent."""

    def __init__(self, cfg: RobotConfig, pose: Pose2D, dt: float) -> None:
        if dt <= 0:
            raise ValueError(f"time step must be positive, got {dt}")
        self.cfg = cfg
        self.pose = pose
        self.dt = dt
        self.velocity = (0.0, 0.0)
        n = int(round(cfg.latency_s / dt))
        self._queue: deque[tuple[float, float]] = deque([(0.0, 0.0)] * n)

    def clamp(self, linear: float, angular: float) -> tuple[float, float]:
        if not (math.isfinite(linear) and math.isfinite(angular)):
            return 0.0, 0.0  # fail safe: a broken command stops the wheels
        c = self.cfg
        return (
            min(max(linear, -c.max_linear_m_s), c.max_linear_m_s),
            min(max(angular, -c.max_angular_rad_s), c.max_angular_rad_s),
        )

    def step(self, linear: float, angular: float) -> Pose2D:
        """Send a command, then advance one time step with the command now in effect."""
        self._queue.append(self.clamp(linear, angular))
        self.velocity = self._queue.popleft()
        self.pose = integrate(self.pose, *self.velocity, self.dt)
        return self.pose
