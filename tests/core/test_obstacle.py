"""Obstacle stop (metric): near pixels inside the robot's corridor and above the ground.

Hand-worked with the default aligned frame (colour intrinsics, Table 4: fx 617.42, fy 617.79,
cx 316.72, cy 244.22 at 640 x 480), the default corridor |x| < 0.315 m, camera 0.45 m up,
ground clearance 0.15 m (a pixel counts only if (v - cy) z / fy < 0.30 m for a level camera).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vinenav.core.camera import CameraMount, Intrinsics, frame_intrinsics
from vinenav.core.obstacle import (
    check_obstacle,
    depth_limits_mm,
    edge_rows,
    lowered_mount,
    min_pixels_for,
    obstacle_mask,
    roi_bounds,
    sample_step,
)
from vinenav.core.planner import Planner
from vinenav.core.settings import ObstacleConfig, VinenavConfig
from vinenav.synthetic.scenes import RowScene, render

CFG = ObstacleConfig()
EVERY = ObstacleConfig(downsample=1)  # every pixel counted
INTR = frame_intrinsics(VinenavConfig().camera)  # aligned: the colour intrinsics


def test_uses_the_colour_intrinsics_when_aligned() -> None:
    camera = VinenavConfig().camera
    assert camera.aligned and camera.color == INTR
    assert frame_intrinsics(replace(camera, aligned=False)) == camera.depth


def test_outer_bound_is_the_whole_frame_by_default() -> None:
    assert roi_bounds((480, 640), CFG) == (0, 480, 0, 640)
    # the old ROI: rows 0.2 * 480 = 96 .. 0.7 * 480 = 336, columns 0.3 * 640 = 192 .. 448
    old = ObstacleConfig(roi_x=(0.3, 0.7), roi_y=(0.2, 0.7))
    assert roi_bounds((480, 640), old) == (96, 336, 192, 448)


def test_counts_only_valid_near_pixels_in_the_corridor() -> None:
    depth = np.full((480, 640), 3000, np.uint16)
    # 500 near pixels: column 200 is (200 - 316.72) * 0.5 / 617.42 = -0.095 m, row 100 is
    # 0.117 m above the camera.
    depth[100:110, 200:250] = 500
    depth[100:110, 250:260] = 0  # invalid: unknown, not near
    # at 0.75 m column 40 is (40 - 316.72) * 0.75 / 617.42 = -0.336 m: outside +-0.315 m
    depth[100:300, 0:41] = 750
    assert check_obstacle(depth, EVERY, INTR) == (True, 500)
    # Sampled (every 4th row and column from 1): rows 101, 105, 109 and columns 201 .. 249,
    # 13 of them: 39 samples x 16 = 624.
    assert check_obstacle(depth, CFG, INTR) == (True, 624)


def test_threshold_is_more_than_min_pixels() -> None:
    depth = np.full((480, 640), 3000, np.uint16)
    depth[100:108, 200:250] = 799  # exactly 400 pixels nearer than 800 mm
    assert check_obstacle(depth, EVERY, INTR) == (False, 400)
    depth[100:108, 200:251] = 799
    assert check_obstacle(depth, EVERY, INTR) == (True, 408)
    depth[100:108, 200:251] = 800  # not nearer than near_mm
    assert check_obstacle(depth, EVERY, INTR) == (False, 0)
    # Sampled: rows 101 and 105, columns 201 .. 249 (13): 26 x 16 = 416 > 400.
    depth[100:108, 200:250] = 799
    assert check_obstacle(depth, CFG, INTR) == (True, 416)
    depth[100:105, 200:250] = 3000  # only row 105 is left: 13 x 16 = 208
    assert check_obstacle(depth, CFG, INTR) == (False, 208)


def test_sampling_and_the_smallest_obstacle_that_stops() -> None:
    # Every 4th row and column from 1: any 24 consecutive rows hold exactly 6 sampled ones, so
    # a 24 x 24 block (576 pixels) is 36 samples x 16 = 576 wherever it lies. A 23 x 23 block
    # (529 pixels, a stop counting every pixel) holds 5 or 6 a side: from row and column 100
    # (samples 101 .. 121) 6 x 6, a stop; from 102 (105 .. 121) 5 x 5 x 16 = 400, no stop. The
    # sampled check's smallest square that always stops is 24 x 24 (counting every pixel, 21 x
    # 21): at 0.8 m and the depth intrinsics (fx 387) that is 5 cm.
    for r, c in ((100, 200), (101, 201), (102, 202), (103, 203)):
        depth = np.full((480, 640), 3000, np.uint16)
        depth[r : r + 24, c : c + 24] = 700
        assert check_obstacle(depth, CFG, INTR) == (True, 576)
    for r, expected in ((100, (True, 576)), (102, (False, 400))):
        depth = np.full((480, 640), 3000, np.uint16)
        depth[r : r + 23, r + 100 : r + 123] = 700
        assert check_obstacle(depth, CFG, INTR) == expected
        assert check_obstacle(depth, EVERY, INTR) == (True, 529)


def test_min_pixels_scales_with_the_frame_area() -> None:
    assert min_pixels_for((480, 640), CFG) == 400
    assert min_pixels_for((240, 320), CFG) == 100  # 400 * 76800 / 307200
    # 320 x 240: intrinsics halved (fx 308.71, cx 158.36); column 100 at 0.7 m is -0.132 m
    depth = np.full((240, 320), 3000, np.uint16)
    depth[50:55, 100:120] = 700  # 100 pixels: not more than 100
    assert check_obstacle(depth, EVERY, INTR) == (False, 100)
    depth[55, 100] = 700
    assert check_obstacle(depth, EVERY, INTR) == (True, 101)
    # Sampled: downsample 4 is given at 640 x 480, so at 320 x 240 every 2nd row and column
    # from 0: rows 50, 52, 54 x columns 100 .. 118 (10) = 30 samples x 4 = 120, a stop.
    assert check_obstacle(depth, CFG, INTR) == (True, 120)


def test_a_smaller_frame_is_sampled_finer() -> None:
    """downsample is given at 640 x 480: the step scales with the frame's side (never above
    downsample, at least 1), so the threshold is as many samples at any size."""
    sizes = ((480, 640), (720, 1280), (360, 480), (240, 424), (240, 320), (120, 160), (30, 40))
    assert [sample_step(s, CFG) for s in sizes] == [4, 4, 3, 2, 2, 1, 1]
    assert sample_step((480, 640), ObstacleConfig(downsample=2)) == 2
    assert sample_step((120, 160), ObstacleConfig(downsample=2)) == 1  # round(0.5) is 0
    # 160 x 120 (intrinsics quartered: fx 154.36, cx 79.18): two near pixels in the corridor
    # are 2 of 25 (min_pixels 400 / 16), not 2 samples x 16 = 32 > 25 (a stop at step 4).
    depth = np.full((120, 160), 3000, np.uint16)
    depth[40, 80] = depth[44, 84] = 700
    assert min_pixels_for((120, 160), CFG) == 25
    assert check_obstacle(depth, CFG, INTR) == (False, 2)
    depth[40:45, 76:81] = 700  # 25 pixels, and the other one: 26 > 25
    assert check_obstacle(depth, CFG, INTR) == (True, 26)


def test_disabled() -> None:
    depth = np.full((480, 640), 100, np.uint16)
    assert check_obstacle(depth, ObstacleConfig(enabled=False), INTR) == (False, 0)


def test_box_straight_ahead_stops() -> None:
    # A 0.3 m x 1.0 m box at 0.6 m: 0.3 * 617.42 / 0.6 = 309 columns, and every row is on it
    # (the bottom row is (479 - 244.22) * 0.6 / 617.79 = 0.23 m below the camera, i.e. 0.22 m
    # above the ground): about 309 * 480 = 148,000 pixels.
    scene = RowScene(camera_height_m=0.45, obstacle_m=(0.0, 0.6, 0.3, 1.0))
    depth, _ = render(scene, INTR, 0)
    stop, count = check_obstacle(depth, CFG, INTR)
    assert stop and 308 * 480 <= count <= 310 * 480


def test_person_off_centre_inside_the_corridor_stops() -> None:
    # A person seen side-on (0.2 m x 1.75 m) at 0.7 m, 0.25 m off the camera axis: it spans
    # x = 0.15..0.35 m, i.e. columns 450..652 (column 449 is at 0.14997 m). The old ROI
    # (columns 192-447, up to 0.148 m) misses it; the corridor (x < 0.315 m: up to column 594,
    # (594 - 316.72) * 0.7 / 617.42 = 0.3144 m) holds 145 of its columns, all 480 rows (the
    # bottom row is 0.27 m below the camera, 0.18 m above the ground). Sampled: columns
    # 453 .. 593, 36 of them, on 120 rows, x 16.
    scene = RowScene(camera_height_m=0.45, obstacle_m=(0.25, 0.7, 0.2, 1.75))
    depth, _ = render(scene, INTR, 0)
    assert check_obstacle(depth, EVERY, INTR) == (True, 145 * 480)
    assert check_obstacle(depth, CFG, INTR) == (True, 36 * 120 * 16)
    old = ObstacleConfig(roi_x=(0.3, 0.7), roi_y=(0.2, 0.7))
    assert check_obstacle(depth, old, INTR) == (False, 0)


def test_person_beside_the_corridor_does_not_stop() -> None:
    # The same person 0.6 m off the axis (x = 0.5..0.7 m) is outside +-0.315 m, and the ground
    # is nowhere nearer than 0.8 m (that needs row 244.22 + 0.45 * 617.79 / 0.8 = 592).
    scene = RowScene(camera_height_m=0.45, obstacle_m=(0.6, 0.7, 0.2, 1.75))
    depth, _ = render(scene, INTR, 0)
    assert check_obstacle(depth, CFG, INTR) == (False, 0)


@pytest.mark.parametrize(("height", "pitch_down"), [(0.45, 0.0), (0.3, 0.0), (0.45, 20.0)])
def test_ground_in_the_bottom_rows_never_counts(height: float, pitch_down: float) -> None:
    # Camera 0.3 m up, level: the ground is nearer than 0.8 m from row 244.22 + 0.3 * 617.79
    # / 0.8 = 476 down (0.78 m at row 479). Camera 0.45 m up pitched 20 deg down: the bottom
    # row looks 20 + 20.8 deg down, the ground there is at z = 0.64 m. Its height above the
    # ground is 0 (up to the noise), below the 0.15 m clearance.
    scene = RowScene(camera_height_m=height, pitch_deg=pitch_down, noise_k=0.01)
    depth, _ = render(scene, INTR, 0)
    if height < 0.45 or pitch_down > 0:
        assert np.count_nonzero((depth[-1] > 0) & (depth[-1] < 800)) > 600  # near ground
    mount = CameraMount(height_m=height, pitch_deg=-pitch_down)
    assert check_obstacle(depth, CFG, INTR, mount) == (False, 0)


@pytest.mark.parametrize(("offset", "yaw"), [(0.4, -15.0), (-0.4, 15.0), (0.4, 15.0)])
def test_canopy_at_a_skewed_start_does_not_stop(offset: float, yaw: float) -> None:
    # Rows at +-1.25 m, leaf walls 0.6 m thick: the near face is 0.55 m from a camera 0.4 m off
    # centre. Turned 15 deg towards it, the wall reaches the corridor edge x = 0.315 m at
    # l = (0.55 cos 15 - 0.315) / sin 15 = 0.84 m along the row, z = 0.84 cos 15 + 0.55 sin 15
    # = 0.95 m > 0.8 m; nearer wall points (0.72 m at the image edge) are at |x| > 0.315 m.
    scene = RowScene(camera_height_m=0.45, lateral_offset_m=offset, yaw_deg=yaw, noise_k=0.01)
    depth, _ = render(scene, INTR, 0)
    if offset * yaw < 0:  # turned towards the near wall: the canopy is near
        assert np.count_nonzero((depth > 0) & (depth < 800)) > 1000
    assert check_obstacle(depth, CFG, INTR) == (False, 0)


@pytest.mark.parametrize("height", [0.4, 0.5, 0.6])
@pytest.mark.parametrize(
    ("offset", "yaw"), [(0.0, 0.0), (0.35, 20.0), (-0.35, -20.0), (0.35, -20.0)]
)
@pytest.mark.parametrize("pitch", [0.0, 5.0])
def test_open_lane_never_stops(height: float, offset: float, yaw: float, pitch: float) -> None:
    # A Jackal-sized robot, camera 0.4-0.6 m up (the config says 0.45 m, level), off the centre
    # line and turned towards a wall, tilted down up to 5 deg: neither the ground nor the
    # canopy is an obstacle.
    scene = RowScene(
        camera_height_m=height, lateral_offset_m=offset, yaw_deg=yaw, pitch_deg=pitch, noise_k=0.01
    )
    depth, _ = render(scene, INTR, 0)
    assert check_obstacle(depth, CFG, INTR) == (False, 0)


@pytest.mark.parametrize(("distance", "stop"), [(0.5, True), (0.75, True), (1.0, False)])
def test_box_in_the_lane(distance: float, stop: bool) -> None:
    scene = RowScene(obstacle_m=(0.0, distance, 0.3, 1.0))
    depth, _ = render(scene, INTR, 0)
    assert check_obstacle(depth, CFG, INTR)[0] is stop


# A round camera for hand-worked rolls: fx = fy = 500, principal point (320, 240).
ROUND = Intrinsics(width=640, height=480, fx=500.0, fy=500.0, cx=320.0, cy=240.0)


def test_roll_rotates_the_ray_about_the_optical_axis() -> None:
    # Pixel (u 570, v 240): ray (0.5, 0) per metre of depth. Level: |x| = 0.5 z < 0.315 m up
    # to z = 630 mm, always above the clearance. Rolled 30 deg (right side down): x = 0.5
    # cos 30 z = 0.433 z < 0.315 up to 727.5 mm -> 728, height 0.45 - 0.5 sin 30 z > 0.15 up
    # to 1.2 m. Pixel (u 320, v 430): ray (0, 0.38). Level: height 0.45 - 0.38 z > 0.15 up
    # to 789.5 mm -> 790. Rolled: x = -0.38 sin 30 z = -0.19 z (to 1658 mm), height
    # 0.45 - 0.38 cos 30 z up to 911.6 mm, so near_mm (800) bounds it.
    level = CameraMount(height_m=0.45)
    rolled = CameraMount(height_m=0.45, roll_deg=30.0)
    flat, _ = depth_limits_mm((480, 640), ROUND, CFG, level)
    tilted, _ = depth_limits_mm((480, 640), ROUND, CFG, rolled)
    assert (int(flat[240, 570]), int(flat[430, 320])) == (630, 790)
    assert (int(tilted[240, 570]), int(tilted[430, 320])) == (728, 800)
    # Left of the centre at (u 70, v 240) the rolled ray points up: only the corridor bounds it.
    assert int(tilted[240, 70]) == 728
    depth = np.full((480, 640), 3000, np.uint16)
    depth[240, 570], depth[430, 320] = 700, 795  # within the rolled limits, not the level
    mask, _ = obstacle_mask(depth, CFG, ROUND, rolled)
    assert bool(mask[240, 570]) and bool(mask[430, 320])
    mask, _ = obstacle_mask(depth, CFG, ROUND, level)
    assert not mask[240, 570] and not mask[430, 320]


def test_planner_reads_the_mount_from_the_camera() -> None:
    # A patch 0.75 m ahead in rows 380..479, columns 200..439 (|x| <= 0.15 m): its rows lie
    # (v - 244.22) 0.75 / 617.79 = 0.165 .. 0.285 m below the camera. With the default mount
    # (0.45 m up) they are 0.165 .. 0.285 m above the ground, over the 0.15 m clearance:
    # 24000 obstacle pixels. With camera.mount.height_m 0.2 they are under it: none.
    cfg = VinenavConfig()
    depth = np.full((480, 640), 3000, np.uint16)
    depth[380:480, 200:440] = 750
    assert Planner(cfg).plan(depth).reason == "obstacle"
    low = replace(cfg, camera=replace(cfg.camera, mount=CameraMount(height_m=0.2)))
    assert Planner(low).plan(depth).reason != "obstacle"


def test_the_bottom_edge_counts_a_little_farther() -> None:
    # Camera 1.2 m up, level, ROUND. The edge is the bottom round(0.04 x 480) = 19 rows,
    # 461 .. 479. At (u 321, v 477) the ray is (0.002, 0.474): the clearance allows z <
    # 1.05 / 0.474 = 2.2 m, the corridor 157 m, so near_mm bounds it: 1.25 x 800 = 1000 mm at
    # the edge, 800 mm just above it (row 460).
    high = CameraMount(height_m=1.2)
    assert edge_rows(480) == 19
    limit, _ = depth_limits_mm((480, 640), ROUND, CFG, high)
    assert (int(limit[477, 321]), int(limit[461, 321]), int(limit[460, 321])) == (1000, 1000, 800)
    # A box top 0.9 m away at the edge (sampled rows 461 .. 477: 5, columns 301 .. 377: 20):
    # 100 samples x 16 = 1600, a stop; the same 0.9 m in rows 440 .. 459 is no obstacle.
    depth = np.full((480, 640), 3000, np.uint16)
    depth[461:480, 300:380] = 900
    assert check_obstacle(depth, CFG, ROUND, high) == (True, 1600)
    depth = np.full((480, 640), 3000, np.uint16)
    depth[440:460, 300:380] = 900
    assert check_obstacle(depth, CFG, ROUND, high) == (False, 0)


def _box_top_frame(with_ground: bool) -> np.ndarray:
    """ROUND, columns 300 .. 340: a box's top 0.45 m below the camera in rows 440 .. 479 (z =
    450 / ky mm, ky = (v - 240) / 500: 1125 .. 941 mm) and, with_ground, the ground 1.0 m
    below the camera behind it in rows 420 .. 439 (z = 1000 / ky: 2778 .. 2513 mm)."""
    depth = np.zeros((480, 640), np.uint16)
    ky = (np.arange(480) - 240.0) / 500.0
    rows = np.arange(440, 480)
    depth[rows, 300:341] = np.rint(450.0 / ky[rows])[:, None].astype(np.uint16)
    if with_ground:
        rows = np.arange(420, 440)
        depth[rows, 300:341] = np.rint(1000.0 / ky[rows])[:, None].astype(np.uint16)
    return depth


def test_a_box_top_taken_for_the_ground_still_stops() -> None:
    # The mount says 0.45 m: the box's top is its ground, nothing is above it. The ground seen
    # behind the box lies 0.55 m below that plane (over 0.25 m), inside the corridor and
    # within 3 m: sampled rows 421 .. 437 (5) x columns 301 .. 337 (10) = 50 x 16 = 800 > 400.
    # Their median drop below the camera is 1.0 m, so the ground moves to 1.0 m: the box top
    # is 0.55 m high, and at the bottom edge nearer than 1000 mm in rows 469, 473, 477 (row
    # 465 reads 450 / 0.45 = 1000 mm, not nearer): 3 x 10 x 16 = 480, a stop.
    box = CameraMount(height_m=0.45)
    depth = _box_top_frame(with_ground=True)
    assert lowered_mount(depth, CFG, ROUND, box) == replace(box, height_m=1.0)
    assert check_obstacle(depth, CFG, ROUND, box) == (True, 480)
    # A configured mount (no estimate) is taken as it is: a pitch error also puts the far
    # ground under its plane, and lowering the ground would then lift the near ground.
    assert check_obstacle(depth, CFG, ROUND, box, estimated=False) == (False, 0)
    # Without the ground behind it nothing says the plane is no ground.
    depth = _box_top_frame(with_ground=False)
    assert lowered_mount(depth, CFG, ROUND, box) is None
    assert check_obstacle(depth, CFG, ROUND, box) == (False, 0)
