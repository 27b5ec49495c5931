"""The detector on ray-cast vineyard rows: offsets, yaw, sky, range, holes, noise, washout.

Expected column: any point of the lane centre line beyond the near edge of the far field is
a correct aim, so the window centre must lie between the column of the lane centre at that
distance and the lane's vanishing point (both from the camera geometry, see
``vinenav.bench.depth.lane_interval``). The near edge is taken at 0.8 x the threshold distance
(0.8 x 0.5 x 8 m = 3.2 m: depth noise of sigma 0.01 z^2 = 0.16 m at 4 m lets a little nearer
depth in). The margin is 8 px: the 4x coarser mask moves each region edge by up to 4 px, and
noise moves the threshold contour on the canopy walls by a few more.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from vinenav.bench.depth import lane_interval, paper_detector
from vinenav.core.control import control_law
from vinenav.core.detector import detect_window
from vinenav.core.settings import VinenavConfig
from vinenav.synthetic.scenes import RowScene, render

CONFIG = VinenavConfig()
INTR = CONFIG.camera.depth
DET = CONFIG.detector
NEAR_M = 0.8 * DET.far_ratio * CONFIG.camera.max_depth_mm / 1000.0
MARGIN_PX = 8.0
NOISY = RowScene(noise_k=0.01, invalid_fraction=0.03)


def window_column(scene: RowScene, seed: int = 0, cfg: object = DET) -> float | None:
    depth, _ = render(scene, INTR, seed)
    det = detect_window(depth, cfg, CONFIG.camera.max_depth_mm)  # type: ignore[arg-type]
    return None if det.window is None else det.window.center_x


def assert_in_lane(scene: RowScene, seed: int = 0, margin_px: float = MARGIN_PX) -> float:
    col = window_column(scene, seed)
    lo, hi = lane_interval(scene, INTR, NEAR_M, margin_px)
    assert col is not None, "no window"
    assert lo <= col <= hi, f"window centre {col} outside [{lo:.1f}, {hi:.1f}]"
    return col


@pytest.mark.parametrize("sky", ["far", "invalid"])
@pytest.mark.parametrize("yaw", [-20.0, 0.0, 20.0])
@pytest.mark.parametrize("offset", [-0.35, 0.0, 0.35])
def test_offset_and_yawed_camera(offset: float, yaw: float, sky: str) -> None:
    scene = NOISY.with_(lateral_offset_m=offset, yaw_deg=yaw, sky=sky, holes=3)
    col = assert_in_lane(scene, seed=int(100 + 10 * offset + yaw))
    if yaw != 0:
        # Camera turned left (yaw > 0, REP 103): the row end is right of centre, d > 0, and the
        # robot turns right (angular < 0), back towards the row's direction.
        _, angular = control_law(col - INTR.width / 2, INTR.width, CONFIG.control)
        assert math.copysign(1, angular) == -math.copysign(1, yaw)


def test_straight_and_centred_is_straight_ahead() -> None:
    col = assert_in_lane(NOISY)
    # Centred camera: the lane is symmetric about the principal point cx = 321.9 (+0.5).
    assert abs(col - (INTR.cx + 0.5)) <= 4.0


@pytest.mark.parametrize("beyond", ["far", "invalid"])
@pytest.mark.parametrize("row_end", [10.0, 20.0, 40.0, 60.0])
def test_row_end_distance(row_end: float, beyond: str) -> None:
    assert_in_lane(NOISY.with_(row_end_m=row_end, beyond=beyond, lateral_offset_m=0.2, yaw_deg=-8))


@pytest.mark.parametrize("sky", ["far", "invalid"])
@pytest.mark.parametrize(
    "holes",
    [
        ((-1, 1.2, 2.2, 0.1, 0.9),),  # a big gap low in the near left canopy
        ((1, 1.0, 2.5, 0.0, 1.2),),  # a missing vine: the view into the next lane
        ((-1, 1.5, 2.5, 0.0, 1.0), (1, 2.0, 2.8, 0.2, 0.9)),
        ((1, 1.5, 2.0, 0.1, 0.6), (1, 3.0, 3.5, 0.8, 1.4), (-1, 2.5, 3.0, 1.2, 1.8)),
    ],
)
def test_canopy_holes(holes: tuple[tuple[float, ...], ...], sky: str) -> None:
    assert_in_lane(NOISY.with_(hole_boxes=holes, sky=sky))


@pytest.mark.parametrize("seed", range(6))
def test_many_random_holes(seed: int) -> None:
    # A hole that touches the far field really is connected far field: it merges with the row
    # end and widens the box by up to its width. 16 px of d near d = 0 changes the angular
    # command by (16 / 320)^2 = 0.25 % of its maximum.
    scene = NOISY.with_(holes=8, sky="far" if seed % 2 else "invalid")
    assert_in_lane(scene, seed, margin_px=16.0)


@pytest.mark.parametrize("invalid", [0.0, 0.05])
def test_invalid_pixels_and_noise(invalid: float) -> None:
    assert_in_lane(RowScene(noise_k=0.02, invalid_fraction=invalid, lateral_offset_m=-0.3))


@pytest.mark.parametrize("washout", [0.75, 0.9])
def test_washed_out_depth_gives_no_window(washout: float) -> None:
    depth, _ = render(NOISY.with_(washout=washout), INTR, 0)
    det = detect_window(depth, DET, CONFIG.camera.max_depth_mm)
    assert (det.window, det.reason) == (None, "too little valid depth")


@pytest.mark.parametrize("offset", [-0.35, 0.35])
def test_sky_cut_fixes_the_plain_detector(offset: float) -> None:
    # With the sky far, the paper's bounding box spans the V between the canopy tops and its
    # centre moves outside the lane interval, over-steering away from the offset.
    scene = NOISY.with_(sky="far", lateral_offset_m=offset, invalid_fraction=0.0)
    lo, hi = lane_interval(scene, INTR, NEAR_M, MARGIN_PX)
    plain = window_column(scene, cfg=paper_detector(DET))
    assert plain is not None and not lo <= plain <= hi
    assert_in_lane(scene)
    no_sky = window_column(scene.with_(sky="invalid"), cfg=paper_detector(DET))
    assert no_sky is not None and lo <= no_sky <= hi


def test_hole_test_fixes_the_plain_detector() -> None:
    scene = NOISY.with_(hole_boxes=((-1, 1.2, 2.2, 0.1, 0.9),), sky="far", invalid_fraction=0.0)
    lo, hi = lane_interval(scene, INTR, NEAR_M, MARGIN_PX)
    no_hole_test = dataclasses.replace(DET, min_border_ratio=0.0)
    col = window_column(scene, cfg=no_hole_test)
    assert col is not None and col < lo  # the gap in the left canopy wins
    assert_in_lane(scene)


@pytest.mark.parametrize("sky", ["far", "invalid"])
@pytest.mark.parametrize("pitch", [-8.0, 8.0])
def test_pitched_camera(pitch: float, sky: str) -> None:
    # Uneven ground tilts the camera and moves the horizon by fy tan(8 deg) = 54 px while the sky
    # cut stays at a fixed row. What is left below the cut is still centred on the lane: the
    # narrow part of the V near the horizon (tilted up) or the far ground (tilted down).
    assert_in_lane(NOISY.with_(pitch_deg=pitch, sky=sky, lateral_offset_m=0.35, yaw_deg=10.0))


TRUNKS = ((-1, 0.0, 60.0, 0.0, 0.2), (1, 0.0, 60.0, 0.0, 0.2))  # see-through up to 0.2 m


@pytest.mark.parametrize(("offset", "yaw"), [(0.0, 0.0), (0.3, 10.0), (-0.3, -15.0)])
def test_trunk_zone_seen_through(offset: float, yaw: float) -> None:
    # Below 0.2 m the canopy is bare trunks: the next lane shows through as a far band along the
    # whole row. The column profile keeps the box on the tall part between the canopies.
    scene = NOISY.with_(hole_boxes=TRUNKS, lateral_offset_m=offset, yaw_deg=yaw, sky="far")
    assert_in_lane(scene)
