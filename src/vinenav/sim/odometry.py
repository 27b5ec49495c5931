"""Simulated wheel odometry: the robot's true motion with a wheel odometer's errors.

Per episode a linear scale error (wheel radius, tyre pressure: ``scale_error_sd``), a yaw
scale error (skid-steer slip in turns: ``yaw_scale_error_sd``) and a yaw-rate bias
(``yaw_bias_sd_rad_s``) are drawn; per step white noise on both measured velocities. The
pose is integrated from the measured velocities in the odometry's own frame, which starts
at the true start pose (so drift is the only difference). Its generator is its own (seeded
from the vineyard's seed), so the odometry never changes what the rest of an episode draws.
"""

from __future__ import annotations

import math

import numpy as np

from vinenav.sim.config import OdometryConfig
from vinenav.sim.robot import Pose2D, integrate


class WheelOdometry:
    """Integrates the measured velocities; :attr:`pose` is what the robot believes."""

    def __init__(self, cfg: OdometryConfig, start: Pose2D, seed: int) -> None:
        self.rng = np.random.default_rng([seed, 0x0D0])
        self.cfg = cfg
        self.scale = 1.0 + float(self.rng.normal(0.0, cfg.scale_error_sd))
        self.yaw_scale = 1.0 + float(self.rng.normal(0.0, cfg.yaw_scale_error_sd))
        self.yaw_bias = float(self.rng.normal(0.0, cfg.yaw_bias_sd_rad_s))
        self.pose = start

    def step(self, linear: float, angular: float, dt: float) -> Pose2D:
        """Advance by the true velocities (linear m/s, angular rad/s) over ``dt`` s."""
        moving = abs(linear) > 1e-6 or abs(angular) > 1e-6
        v = linear * self.scale + (
            float(self.rng.normal(0.0, self.cfg.linear_noise_m_s)) if moving else 0.0
        )
        w = angular * self.yaw_scale + (
            self.yaw_bias + float(self.rng.normal(0.0, self.cfg.angular_noise_rad_s))
            if moving
            else 0.0
        )
        self.pose = integrate(self.pose, v, w, dt)
        return self.pose

    def as_tuple(self) -> tuple[float, float, float]:
        p = self.pose
        return (p.x, p.y, p.yaw)


def drift(odom: Pose2D, truth: Pose2D) -> tuple[float, float]:
    """(position error m, heading error rad) of the odometry against the truth, both in
    the frame the odometry started in (the true start pose)."""
    err = math.atan2(math.sin(odom.yaw - truth.yaw), math.cos(odom.yaw - truth.yaw))
    return math.hypot(odom.x - truth.x, odom.y - truth.y), err
