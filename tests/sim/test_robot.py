"""Differential drive and analytic collisions, against values worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vinenav.sim.collision import polygon_gap, rect_circle_distance
from vinenav.sim.config import RobotConfig
from vinenav.sim.robot import DiffDrive, Pose2D, integrate

JACKAL_L, JACKAL_W = 0.508, 0.430


def test_straight_and_quarter_circle() -> None:
    p = integrate(Pose2D(1.0, 2.0, 0.0), 0.5, 0.0, 2.0)
    assert (p.x, p.y, p.yaw) == pytest.approx((2.0, 2.0, 0.0))
    # v = 1 m/s, w = 1 rad/s for pi/2 s: a quarter of the unit circle, turning left.
    q = integrate(Pose2D(0.0, 0.0, 0.0), 1.0, 1.0, math.pi / 2)
    assert (q.x, q.y, q.yaw) == pytest.approx((1.0, 1.0, math.pi / 2))


@given(st.floats(-2, 2), st.floats(-3, 3), st.floats(0.01, 1.0))
def test_mirror_symmetry_of_turns(v: float, w: float, dt: float) -> None:
    """Turning right is the mirror image (y -> -y) of turning left."""
    a = integrate(Pose2D(0.0, 0.0, 0.0), v, w, dt)
    b = integrate(Pose2D(0.0, 0.0, 0.0), v, -w, dt)
    assert (a.x, a.y, a.yaw) == pytest.approx((b.x, -b.y, -b.yaw), abs=1e-9)


def test_latency_delays_commands_by_whole_steps() -> None:
    robot = DiffDrive(RobotConfig(latency_s=0.2), Pose2D(0.0, 0.0, 0.0), dt=0.1)
    robot.step(1.0, 0.0)
    robot.step(1.0, 0.0)
    assert robot.pose.x == 0.0  # two steps of latency: still standing
    robot.step(1.0, 0.0)
    assert robot.pose.x == pytest.approx(0.1)


def test_limits_and_fail_safe() -> None:
    robot = DiffDrive(RobotConfig(latency_s=0.0), Pose2D(0.0, 0.0, 0.0), dt=0.5)
    robot.step(5.0, -9.0)
    assert robot.velocity == (2.0, -4.0)  # Jackal: 2.0 m/s; turn-rate limit 4 rad/s
    robot.step(float("nan"), 0.3)
    assert robot.velocity == (0.0, 0.0)
    with pytest.raises(ValueError, match="time step must be positive, got 0.0"):
        DiffDrive(RobotConfig(), Pose2D(0.0, 0.0, 0.0), dt=0.0)


def test_footprint_to_circle_gap() -> None:
    origin = Pose2D(0.0, 0.0, 0.0)
    # Ahead: 1.0 - 0.254 (half length) - 0.1 (radius); beside: 1.0 - 0.215 - 0.1.
    gaps = rect_circle_distance(
        origin, JACKAL_L, JACKAL_W, np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.array([0.1, 0.1])
    )
    assert gaps.tolist() == pytest.approx([0.646, 0.685])
    turned = Pose2D(0.0, 0.0, math.pi / 2)  # now the circle at (0, 1) is ahead
    gap = rect_circle_distance(
        turned, JACKAL_L, JACKAL_W, np.array([0.0]), np.array([1.0]), np.array([0.1])
    )
    assert gap[0] == pytest.approx(0.646)
    # Corner: the nearest point is the corner (0.254, 0.215); circle at (0.554, 0.615), r 0.1.
    corner = rect_circle_distance(
        origin, JACKAL_L, JACKAL_W, np.array([0.554]), np.array([0.615]), np.array([0.1])
    )
    assert corner[0] == pytest.approx(0.5 - 0.1)


def test_polygon_gap_of_boxes() -> None:
    a = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert polygon_gap(a, a + [1.5, 0.0]) == pytest.approx(0.5)
    assert polygon_gap(a, a + [0.5, 0.5]) == 0.0
    assert polygon_gap(a, a + [4.0, 5.0]) == pytest.approx(5.0)  # corner (1,1) to (4,5)
