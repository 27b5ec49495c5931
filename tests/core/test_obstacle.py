"""Obstacle stop: near pixels in the central ROI; the ground and an open lane never stop."""

from __future__ import annotations

import numpy as np
import pytest

from vinenav.core.obstacle import check_obstacle, roi_bounds
from vinenav.core.settings import ObstacleConfig, VinenavConfig
from vinenav.core.synthetic import RowScene, render

CFG = ObstacleConfig()


def test_roi_of_a_640x480_frame() -> None:
    # rows 0.2 * 480 = 96 .. 0.7 * 480 = 336, columns 0.3 * 640 = 192 .. 0.7 * 640 = 448
    assert roi_bounds((480, 640), CFG) == (96, 336, 192, 448)


def test_counts_only_valid_near_pixels_inside_the_roi() -> None:
    depth = np.full((480, 640), 3000, np.uint16)
    depth[100:110, 200:250] = 500  # 500 near pixels in the ROI
    depth[100:110, 250:260] = 0  # invalid: unknown, not near
    depth[400:480, :] = 300  # below the ROI
    depth[100:200, 0:150] = 300  # left of the ROI
    assert check_obstacle(depth, CFG) == (True, 500)


def test_threshold_is_more_than_min_pixels() -> None:
    depth = np.full((480, 640), 3000, np.uint16)
    depth[100:108, 200:250] = 799  # exactly 400 pixels nearer than 800 mm
    assert check_obstacle(depth, CFG) == (False, 400)
    depth[100:108, 200:251] = 799
    assert check_obstacle(depth, CFG) == (True, 408)
    depth[100:108, 200:251] = 800  # not nearer than near_mm
    assert check_obstacle(depth, CFG) == (False, 0)


def test_disabled() -> None:
    depth = np.full((480, 640), 100, np.uint16)
    assert check_obstacle(depth, ObstacleConfig(enabled=False)) == (False, 0)


@pytest.mark.parametrize("height", [0.4, 0.5, 0.6])
@pytest.mark.parametrize(
    ("offset", "yaw"), [(0.0, 0.0), (0.35, 20.0), (-0.35, -20.0), (0.35, -20.0)]
)
@pytest.mark.parametrize("pitch", [0.0, 5.0])
def test_open_lane_never_stops(height: float, offset: float, yaw: float, pitch: float) -> None:
    # A Jackal-sized robot, camera 0.4-0.6 m up, off the centre line and turned towards a wall,
    # tilted down up to 5 deg: neither the ground nor the canopy is an obstacle.
    scene = RowScene(
        camera_height_m=height, lateral_offset_m=offset, yaw_deg=yaw, pitch_deg=pitch, noise_k=0.01
    )
    depth, _ = render(scene, VinenavConfig().camera.depth, 0)
    assert check_obstacle(depth, CFG) == (False, 0)


@pytest.mark.parametrize(("distance", "stop"), [(0.5, True), (0.75, True), (1.0, False)])
def test_box_in_the_lane(distance: float, stop: bool) -> None:
    scene = RowScene(obstacle_m=(0.0, distance, 0.3, 1.0))
    depth, _ = render(scene, VinenavConfig().camera.depth, 0)
    assert check_obstacle(depth, CFG)[0] is stop
