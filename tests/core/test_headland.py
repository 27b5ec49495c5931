"""The headland turn's shapes (worked out by hand) and the path follower's limits."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.core.headland import PathFollower, plan_turn, turn_shape
from vinenav.core.settings import BlockConfig

CFG = BlockConfig()  # headland 5 m, exit 1.2 m, margin 0.6 m: room 5 - 1.2 - 0.6 - 0.35 = 2.85 m


def headings(points: np.ndarray) -> np.ndarray:
    d = np.diff(points, axis=0)
    return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))


def test_one_lane_over_is_a_half_circle_of_half_the_spacing() -> None:
    shape = turn_shape(2.5, CFG)
    assert not isinstance(shape, str)
    kind, r, depth, pts = shape
    assert (kind, r, depth) == ("u-turn", 1.25, 1.25)
    assert pts[0] == pytest.approx([0.0, 0.0], abs=1e-9)
    # it ends on the next lane's line, heading back, 0.3 m outside the row ends (x = -1.2)
    assert pts[-1] == pytest.approx([-0.9, 2.5])
    assert pts[:, 0].max() == pytest.approx(1.25, abs=1e-3)
    assert headings(pts)[-1] == pytest.approx(math.pi, abs=1e-6)
    assert np.hypot(*np.diff(pts, axis=0).T).max() <= 0.05 + 1e-9


def test_right_is_the_mirror_of_left() -> None:
    left, right = turn_shape(2.5, CFG), turn_shape(-2.5, CFG)
    assert not isinstance(left, str) and not isinstance(right, str)
    assert right[3] == pytest.approx(left[3] * [1.0, -1.0])


def test_tighter_than_the_robot_turns_is_a_bulb() -> None:
    shape = turn_shape(1.0, CFG)  # half of 1.0 m is below min_turn_radius_m 0.6
    assert not isinstance(shape, str)
    kind, r, depth, pts = shape
    alpha = math.acos((1.0 / 1.2 + 1.0) / 2.0)  # 0.4111 rad
    assert (kind, r) == ("bulb", 0.6)
    assert depth == pytest.approx(1.2 * math.sin(alpha) + 0.6)  # 1.0796 m
    assert pts[:, 0].max() == pytest.approx(depth, abs=1e-3)
    # away first: the middle arc's centre lies at y = 1.0 / 2, its lowest point r below
    assert pts[:, 1].min() == pytest.approx(0.5 - 0.6, abs=1e-3)
    assert pts[-1] == pytest.approx([-0.9, 1.0])


def test_a_wide_skip_in_a_shallow_headland_is_flat() -> None:
    shape = turn_shape(7.5, CFG)  # three lanes over: half is 3.75 m, room 2.85 m
    assert not isinstance(shape, str)
    kind, r, depth, pts = shape
    assert (kind, r, depth) == ("flat", pytest.approx(2.85), pytest.approx(2.85))
    assert pts[:, 0].max() == pytest.approx(2.85, abs=1e-3)
    assert pts[-1] == pytest.approx([-0.9, 7.5])


@pytest.mark.parametrize(
    ("lateral", "cfg", "message"),
    [
        (0.3, CFG, r"^the next lane is \+0\.30 m over: too close to turn into$"),
        (
            2.5,
            replace(CFG, headland_m=4.0, exit_m=3.0),
            r"^headland 4\.0 m too shallow: the turn needs 4\.5 m$",
        ),
        (
            0.6,
            replace(CFG, min_turn_radius_m=2.0),
            r"^headland 5\.0 m too shallow for a bulb turn reaching 5\.3 m beyond the exit "
            r"\(tightest radius 2\.00 m\)$",
        ),
    ],
)
def test_no_fitting_turn_is_a_reason(lateral: float, cfg: BlockConfig, message: str) -> None:
    shape = turn_shape(lateral, cfg)
    assert isinstance(shape, str)
    assert __import__("re").match(message, shape)


def test_every_arc_is_at_least_the_tightest_radius() -> None:
    for lateral in (1.0, 2.5, 5.0, 7.5, -2.2):
        shape = turn_shape(lateral, CFG)
        assert not isinstance(shape, str)
        pts = shape[3]
        step = np.hypot(*np.diff(pts, axis=0).T)
        turn = np.abs(np.diff(headings(pts)))
        curvature = turn / step[1:]
        assert curvature.max() <= 1.0 / CFG.min_turn_radius_m + 0.05


def test_plan_turn_puts_the_shape_at_the_exit_pose() -> None:
    plan = plan_turn((10.0, 5.0, math.pi / 2), 2.5, CFG)
    assert not isinstance(plan, str)
    # heading +y, left is -x: the next lane's line is x = 7.5, the end 0.9 m back (y = 4.1)
    assert plan.points[0] == pytest.approx([10.0, 5.0])
    assert plan.points[-1] == pytest.approx([7.5, 4.1])
    assert plan.length_m == pytest.approx(math.pi * 1.25 + 0.9, abs=0.01)


def drive(follower: PathFollower, pose: tuple[float, float, float], steps: int) -> tuple:
    x, y, yaw = pose
    for _ in range(steps):
        if follower.done((x, y, yaw)):
            break
        v, w = follower.step((x, y, yaw))
        if abs(w) < 1e-9:
            x, y = x + 0.1 * v * math.cos(yaw), y + 0.1 * v * math.sin(yaw)
        else:
            y1 = yaw + 0.1 * w
            x += v / w * (math.sin(y1) - math.sin(yaw))
            y -= v / w * (math.cos(y1) - math.cos(yaw))
            yaw = y1
    return x, y, yaw


def test_the_follower_drives_the_u_turn_to_its_end() -> None:
    plan = plan_turn((0.0, 0.0, 0.0), 2.5, CFG)
    assert not isinstance(plan, str)
    follower = PathFollower(plan.points, 0.5, 1.0, 1.0, 0.48)
    x, y, yaw = drive(follower, (0.0, 0.0, 0.0), 400)
    assert follower.done((x, y, yaw))
    assert (x, y) == pytest.approx((-0.9, 2.5), abs=0.15)
    assert math.cos(yaw) == pytest.approx(-1.0, abs=0.01)


finite = st.floats(-50.0, 50.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    lateral=st.floats(-8.0, 8.0).filter(lambda v: abs(v) >= 0.5),
    speed=st.floats(0.05, 2.0),
    max_linear=st.floats(0.0, 2.0),
    max_angular=st.floats(0.0, 4.0),
    poses=st.lists(st.tuples(finite, finite, st.floats(-10.0, 10.0)), min_size=1, max_size=20),
)
def test_every_command_is_within_the_limits_for_any_odometry(
    lateral: float,
    speed: float,
    max_linear: float,
    max_angular: float,
    poses: list[tuple[float, float, float]],
) -> None:
    plan = plan_turn((1.0, 2.0, 0.3), lateral, CFG)
    if isinstance(plan, str):
        return
    follower = PathFollower(plan.points, speed, max_linear, max_angular, 0.5)
    for pose in poses:
        v, w = follower.step(pose)
        assert math.isfinite(v) and math.isfinite(w)
        assert 0.0 <= v <= min(speed, max_linear) + 1e-12
        assert abs(w) <= max_angular + 1e-12


def test_a_path_needs_two_points() -> None:
    with pytest.raises(ValueError, match=r"^a path needs at least two points$"):
        PathFollower(np.zeros((1, 2)), 0.5, 1.0, 1.0, 0.5)
