"""The ray-cast row generator against geometry worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vinenav.core.camera import Intrinsics
from vinenav.errors import ConfigError
from vinenav.synthetic.scenes import (
    RowScene,
    corridor_frame,
    lane_centre_column,
    render,
    vanishing_column,
)

# A simple camera: f = 100 px, principal point at the centre of a 200 x 100 frame.
CAM = Intrinsics(width=200, height=100, fx=100.0, fy=100.0, cx=100.0, cy=50.0)


def test_ground_depth_below_the_horizon() -> None:
    depth, _ = render(RowScene(camera_height_m=0.5), CAM, 0)
    # Row 60 is 10 px below the horizon: the ground is at z = f * h / 10 = 100 * 0.5 / 10 = 5 m.
    assert depth[60, 100] == 5000
    # Row 75: z = 100 * 0.5 / 25 = 2 m.
    assert depth[75, 100] == 2000


def test_canopy_wall_depth() -> None:
    # Inner face of the right row at X = 1.25 - 0.3 = 0.95 m. Column 195 (95 px right of the
    # centre) sees it at z = 0.95 * 100 / 95 = 1 m; row 50 is at camera height (on the wall).
    depth, _ = render(RowScene(), CAM, 0)
    assert depth[50, 195] == 1000
    assert depth[50, 5] == 1000  # the left wall, mirrored


def test_sky_and_beyond_range() -> None:
    invalid, _ = render(RowScene(sky="invalid"), CAM, 0)
    far, _ = render(RowScene(sky="far"), CAM, 0)
    assert invalid[0, 100] == 0 and far[0, 100] == 8000  # straight up the lane: sky
    # Row 52: ground at 100 * 0.5 / 2 = 25 m, beyond the 8 m range.
    assert invalid[52, 100] == 0
    assert render(RowScene(beyond="far"), CAM, 0)[0][52, 100] == 8000


def test_vanishing_point_and_lane_centre() -> None:
    # Turned right by 10 deg (yaw -10, REP 103): the row's direction appears left of centre,
    # at cx - f tan(10 deg).
    scene = RowScene(yaw_deg=-10.0)
    assert vanishing_column(scene, CAM) == pytest.approx(100.5 - 100 * math.tan(math.radians(10)))
    # 0.2 m right of the centre line: the lane centre 4 m ahead is 0.2 m to the left.
    off = RowScene(lateral_offset_m=0.2)
    assert lane_centre_column(off, CAM, 4.0) == pytest.approx(100.5 - 100 * 0.2 / 4)
    assert vanishing_column(off, CAM) == pytest.approx(100.5)


def test_yaw_mirrors_the_frame() -> None:
    right, _ = render(RowScene(yaw_deg=12.0, lateral_offset_m=0.1), CAM, 0)
    left, _ = render(RowScene(yaw_deg=-12.0, lateral_offset_m=-0.1), CAM, 0)
    # cx = 100 sits between columns 99 and 100 in pixel centres (100.5 edge convention), so
    # column u mirrors to 200 - u; compare away from the exact centre column.
    diff = np.abs(right[:, 1:].astype(int) - left[:, 1:][:, ::-1].astype(int))
    assert np.percentile(diff, 99) <= 2


def test_invalid_fraction_noise_and_washout_are_seeded() -> None:
    # Sky and out-of-range read far, so every invalid pixel comes from the two options.
    scene = RowScene(invalid_fraction=0.05, noise_k=0.01, washout=0.3, sky="far", beyond="far")
    a, rgb_a = render(scene, CAM, 3)
    b, rgb_b = render(scene, CAM, 3)
    assert np.array_equal(a, b) and np.array_equal(rgb_a, rgb_b)
    assert not np.array_equal(a, render(scene, CAM, 4)[0])
    # 1 - (1 - 0.05) * (1 - 0.3) = 0.335 (the random pixels are independent of the blobs)
    assert np.mean(a == 0) == pytest.approx(0.335, abs=0.01)


def test_noise_grows_with_distance_squared() -> None:
    cam = Intrinsics(width=400, height=300, fx=200.0, fy=200.0, cx=200.0, cy=150.0)
    clean, _ = render(RowScene(), cam, 0)
    noisy, _ = render(RowScene(noise_k=0.01), cam, 1)
    near = (clean > 1900) & (clean < 2100)  # sigma = 0.01 * 2^2 = 40 mm
    sigma = np.std(noisy[near].astype(float) - clean[near])
    assert 30 <= sigma <= 50


def test_rgb_has_sky_canopy_and_ground() -> None:
    _, rgb = render(RowScene(), CAM, 0)
    assert rgb.shape == (100, 200, 3) and rgb.dtype == np.uint8
    assert rgb[0, 100, 2] > rgb[0, 100, 1] > rgb[0, 100, 0]  # sky: blue
    assert rgb[50, 195, 1] > rgb[50, 195, 0]  # canopy: green
    assert rgb[95, 100, 0] > rgb[95, 100, 2]  # ground: brown


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"sky": "blue"}, "^sky: must be 'invalid' or 'far', got 'blue'$"),
        ({"beyond": "x"}, "^beyond: must be 'invalid' or 'far', got 'x'$"),
        ({"lateral_offset_m": 1.0}, r"^lateral_offset_m: 1.0 puts the camera inside the canopy"),
        ({"camera_height_m": 0.0}, "^camera_height_m: must be above the ground, got 0.0$"),
        ({"washout_at": "sky"}, "^washout_at: must be .anywhere. or .horizon., got .sky.$"),
        ({"speckle_fraction": -0.1}, r"^speckle_fraction: must be in \[0, 1\], got -0.1$"),
        ({"washout": 1.5}, r"^washout: must be in \[0, 1\], got 1.5$"),
    ],
)
def test_bad_scenes(changes: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        RowScene(**changes)  # type: ignore[arg-type]


def test_corridor_frame_layout() -> None:
    depth = corridor_frame((20, 30), [(10, 8, 4, 3)], ring_px=2)
    assert depth[9, 11] == 7000  # inside the far rectangle
    assert depth[6, 8] == 3400  # in the ring
    assert depth[0, 0] == 1500  # background
    assert np.count_nonzero(depth == 7000) == 12
    assert np.count_nonzero(depth == 3400) == 8 * 7 - 12
