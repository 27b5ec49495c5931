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
        ({"washout_at": "sky"}, "^washout_at: must be .anywhere. or .row_end., got .sky.$"),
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


def test_camera_above_a_low_canopy_sees_its_top() -> None:
    # Camera 1 m high over a 0.5 m canopy. Pixel (row 60, column 125) looks along (0.25, 0.1, 1):
    # it drops 0.5 m to the canopy top at z = 0.5 / 0.1 = 5 m, where x = 1.25 m lies on the
    # right row's top (0.95..1.55 m).
    depth, _ = render(RowScene(camera_height_m=1.0, canopy_height_m=0.5), CAM, 0)
    assert depth[60, 125] == 5000
    # Straight up the lane the ground is 1.0 / 0.1 = 10 m away: beyond the 8 m range.
    assert depth[60, 100] == 0


def test_roll_mirrors_the_frame() -> None:
    right, _ = render(RowScene(roll_deg=5.0), CAM, 0)
    left, _ = render(RowScene(roll_deg=-5.0), CAM, 0)
    diff = np.abs(right[:, 1:].astype(int) - left[:, 1:][:, ::-1].astype(int))
    assert np.percentile(diff, 99) <= 2
    # Right side down: the image's right half looks lower, so on one row the ground to the
    # right is nearer than to the left (level: both 100 x 0.5 / 10 = 5 m).
    assert right[60, 110] < 5000 < right[60, 90]
    assert render(RowScene(), CAM, 0)[0][60, 110] == 5000


def test_speckle_and_washout_fragments() -> None:
    scene = RowScene(sky="far", beyond="far", speckle_fraction=0.1)
    plain, _ = render(RowScene(sky="far", beyond="far"), CAM, 1)
    speckled, _ = render(scene, CAM, 1)
    changed = speckled != plain
    assert np.mean(changed) == pytest.approx(0.1, abs=0.01)
    assert speckled[changed].min() >= 200 and speckled[changed].max() <= 8000
    # Half the frame washed, a quarter of it still read: 0.5 x 0.75 = 37.5 % lost.
    washed, _ = render(scene.with_(speckle_fraction=0.0, washout=0.5, washout_keep=0.25), CAM, 1)
    assert np.mean(washed == 0) == pytest.approx(0.375, abs=0.01)
