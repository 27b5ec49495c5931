"""Lane centring: wall edges, their direction and the steering term, on rendered lanes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.config import ConfigError, from_mapping
from vinenav.core.camera import CameraConfig, CameraMount, Intrinsics
from vinenav.core.lane import LaneEstimate, centring_rad_s, estimate_lane
from vinenav.core.planner import Planner
from vinenav.core.settings import LaneConfig, VinenavConfig
from vinenav.synthetic.scenes import RowScene, render

INTR = CameraConfig().color
CFG = LaneConfig()
# RowScene: 2.5 m rows, 0.6 m thick canopy -> inner edges 0.95 m either side of the centre;
# camera 0.5 m high.
HEIGHT_M = 0.5
MOUNT = CameraMount(height_m=HEIGHT_M)


def lane_of(scene: RowScene, intr: Intrinsics = INTR, cfg: LaneConfig = CFG) -> LaneEstimate:
    depth, _ = render(scene, intr)
    est = estimate_lane(depth, cfg, intr, MOUNT)
    assert est is not None
    return est


def test_centred_camera_sees_both_edges_at_0_95_m() -> None:
    est = lane_of(RowScene())
    assert est.left_m == pytest.approx(-0.95, abs=0.005)
    assert est.right_m == pytest.approx(0.95, abs=0.005)
    assert est.width_m == pytest.approx(1.90, abs=0.01)
    assert est.slope == pytest.approx(0.0, abs=0.002)
    assert CFG.min_range_m <= est.range_m <= CFG.max_range_m


def test_camera_right_of_centre_puts_the_lane_centre_left() -> None:
    # RowScene's lateral_offset_m is the camera's position, right positive: 0.2 m right
    # -> walls at -1.15 and +0.75 m -> centre 0.2 m to the left.
    est = lane_of(RowScene(lateral_offset_m=0.2))
    assert (est.left_m, est.right_m) == pytest.approx((-1.15, 0.75), abs=0.005)
    assert est.centre_m == pytest.approx(-0.2, abs=0.005)
    # gain 2 rad/s per m, centre 0.2 m left -> +0.4 rad/s (REP 103: turn left).
    assert centring_rad_s(est, CFG) == pytest.approx(0.4, abs=0.01)


def test_heading_error_is_the_walls_slope() -> None:
    # Turned 5 deg left: the walls run off to the right with slope tan(5 deg) = 0.0875; the
    # lane centre 1.5 m ahead is 1.5 x 0.0875 = 0.131 m right -> -2 x 0.131 = -0.262 rad/s.
    est = lane_of(RowScene(yaw_deg=5.0))
    assert est.slope == pytest.approx(math.tan(math.radians(5.0)), abs=0.003)
    assert est.centre_at(1.5) == pytest.approx(0.131, abs=0.005)
    assert centring_rad_s(est, CFG) == pytest.approx(-0.262, abs=0.01)


def test_offset_and_heading_together() -> None:
    # Camera 0.2 m right and turned 5 deg right: centre line x(z) = -0.2 / cos 5 - z tan 5,
    # at 1.5 m: -0.2008 - 0.1312 = -0.332 m.
    est = lane_of(RowScene(lateral_offset_m=0.2, yaw_deg=-5.0))
    assert est.centre_at(1.5) == pytest.approx(-0.332, abs=0.005)


def test_an_obstacle_in_the_lane_is_not_a_wall() -> None:
    # A box 0.7 m wide and 1.2 m high 2.5 m ahead, 0.1 m right of the centre: its points lie
    # within 0.45 m of the axis (min_wall_offset_m), so the walls and the term are unchanged
    # and the robot does not swerve round it (the obstacle stop handles it). Counted as wall,
    # its faces at -0.25 / +0.45 m would become the "edges".
    box = RowScene(obstacle_m=(0.1, 2.5, 0.7, 1.2))
    est = lane_of(box)
    assert (est.left_m, est.right_m) == pytest.approx((-0.95, 0.95), abs=0.005)
    assert centring_rad_s(est, CFG) == pytest.approx(0.0, abs=0.01)
    fooled = lane_of(box, cfg=LaneConfig(min_wall_offset_m=0.0))
    assert fooled.width_m < 0.6


def test_one_wall_missing_gives_no_estimate_and_no_term() -> None:
    depth, _ = render(RowScene(), INTR)
    depth[:, : INTR.width // 2] = 0  # nothing valid on the left half
    assert estimate_lane(depth, CFG, INTR, MOUNT) is None
    assert centring_rad_s(None, CFG) == 0.0


def test_walls_that_disagree_in_direction_steer_at_the_measured_centre() -> None:
    est = LaneEstimate(left_m=-1.0, right_m=0.6, range_m=3.0, slope=None)
    assert est.centre_at(1.5) == pytest.approx(-0.2)
    assert centring_rad_s(est, CFG) == pytest.approx(0.4)


def test_term_is_clamped_and_off_at_gain_zero() -> None:
    far_left = LaneEstimate(left_m=-3.0, right_m=-1.0, range_m=3.0)  # centre 2 m left
    assert centring_rad_s(far_left, CFG) == pytest.approx(2.0 * 0.6)  # max_offset_m 0.6
    assert centring_rad_s(far_left, LaneConfig(gain_rad_s_per_m=0.0)) == 0.0


def test_planner_adds_the_term_within_the_angular_limit() -> None:
    depth, _ = render(RowScene(lateral_offset_m=0.2, beyond="far"), INTR)
    base = VinenavConfig()
    paper = dataclasses.replace(base, lane=LaneConfig(gain_rad_s_per_m=0.0))
    plain = Planner(paper).plan(depth)
    centred = Planner(base).plan(depth)
    assert plain.source.value == centred.source.value == "depth"
    assert "lane centre -0.20 m" in centred.reason
    assert centred.angular_rad_s - plain.angular_rad_s == pytest.approx(0.4, abs=0.02)
    strong = dataclasses.replace(base, lane=LaneConfig(gain_rad_s_per_m=50.0))
    assert Planner(strong).plan(depth).angular_rad_s == base.control.max_angular_rad_s


def test_planner_says_when_the_walls_are_not_seen() -> None:
    depth, _ = render(RowScene(beyond="far"), INTR)
    # The left wall blanked above the ground zone (rows >= 312; blank there too and the
    # detector calls the frame washed out).
    depth[:312, :300] = 0
    cmd = Planner(VinenavConfig()).plan(depth)
    assert cmd.reason.endswith("lane walls not seen")


# Mirror symmetry: with the principal point in the middle of the frame (cx = (W - 1) / 2), a
# mirrored frame is the same lane seen from the mirrored pose. 641 columns, so that the
# sampled columns (2, 6, ..., 638) are their own mirror image.
SYMMETRIC = dataclasses.replace(INTR, width=641, cx=320.0)


@settings(max_examples=25, deadline=None)
@given(
    offset=st.floats(-0.5, 0.5),
    yaw=st.floats(-12.0, 12.0),
    seed=st.integers(0, 2**31),
)
def test_mirrored_frame_mirrors_the_estimate(offset: float, yaw: float, seed: int) -> None:
    depth, _ = render(RowScene(lateral_offset_m=offset, yaw_deg=yaw, holes=4), SYMMETRIC, seed)
    est = estimate_lane(depth, CFG, SYMMETRIC, MOUNT)
    mirrored = estimate_lane(np.ascontiguousarray(depth[:, ::-1]), CFG, SYMMETRIC, MOUNT)
    assert (est is None) == (mirrored is None)
    if est is None or mirrored is None:
        return
    assert mirrored.left_m == pytest.approx(-est.right_m, abs=1e-9)
    assert mirrored.right_m == pytest.approx(-est.left_m, abs=1e-9)
    assert (mirrored.slope is None) == (est.slope is None)
    if est.slope is not None and mirrored.slope is not None:
        assert mirrored.slope == pytest.approx(-est.slope, abs=1e-9)
    assert centring_rad_s(mirrored, CFG) == pytest.approx(-centring_rad_s(est, CFG), abs=1e-9)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"min_range_m": 5.0, "max_range_m": 4.0}, r"lane\.min_range_m: 5\.0 must be below"),
        ({"min_height_m": 2.0, "max_height_m": 1.0}, r"lane\.min_height_m: 2\.0 must be below"),
        ({"gain_rad_s_per_m": -1.0}, r"lane\.gain_rad_s_per_m: -1\.0 is below the minimum"),
    ],
)
def test_bad_lane_config_names_the_key(data: dict[str, float], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        from_mapping(VinenavConfig, {"lane": data})


def rolled_lane(mount: CameraMount, intr: Intrinsics, half_width_m: float = 0.95) -> np.ndarray:
    """Depth (mm) of two walls at +-half_width_m (2 m high, no ground, no sky) seen by a
    camera with ``mount``'s height and roll, level and looking along the lane."""
    v, u = np.mgrid[0 : intr.height, 0 : intr.width]
    kx, ky = (u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy
    r = math.radians(mount.roll_deg)
    right, down = kx * math.cos(r) - ky * math.sin(r), kx * math.sin(r) + ky * math.cos(r)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(np.abs(right) > 1e-9, half_width_m / np.abs(right), np.inf)
        height = mount.height_m - down * z
    hit = (height >= 0.0) & (height <= 2.0) & (z <= 8.0)
    return np.where(hit, np.rint(z * 1000.0), 0).astype(np.uint16)


def test_a_rolled_camera_finds_the_walls_when_it_knows_its_roll() -> None:
    # Rolled 20 deg, every wall pixel back-projects to |x| = 0.95 m exactly (up to the mm
    # rounding of z) once the ray is turned back about the optical axis. Taken as level, a
    # point's x is x cos 20 + y sin 20 (y: its depth below the camera), so the walls smear
    # sideways and the lane centre moves off.
    intr = Intrinsics(width=640, height=480, fx=500.0, fy=500.0, cx=320.0, cy=240.0)
    mount = CameraMount(height_m=HEIGHT_M, roll_deg=20.0)
    depth = rolled_lane(mount, intr)
    est = estimate_lane(depth, CFG, intr, mount)
    assert est is not None
    assert (est.left_m, est.right_m) == pytest.approx((-0.95, 0.95), abs=0.002)
    assert est.slope == pytest.approx(0.0, abs=0.002)
    assert est.centre_m == pytest.approx(0.0, abs=0.002)
    # Taken as level, the camera believes the lane centre is over 0.1 m to one side.
    level = estimate_lane(depth, CFG, intr, MOUNT)
    assert level is not None and abs(level.centre_m) > 0.1
    # And a level camera on a level render: the same numbers as the rolled pair.
    flat = estimate_lane(rolled_lane(MOUNT, intr), CFG, intr, MOUNT)
    assert flat is not None
    assert (flat.left_m, flat.right_m) == pytest.approx((-0.95, 0.95), abs=0.002)
