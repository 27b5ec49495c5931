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
from vinenav.synthetic.scenes import RowScene, lane_centre_column, render, vanishing_column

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
    # With only readings as far field (the row end beyond range reads nothing, so the row end's
    # region is the lane's last metres in range) and no hole test, the gap in the left canopy
    # is the largest region and wins.
    no_hole_test = dataclasses.replace(DET, min_border_ratio=0.0, open_above_horizon=False)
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


# The misses of issue 13 (item 4), one family each: the window centre must lie within 40 px of
# the row end itself (the lane centre at ``row_end_m``), the figure the issue reports.
ROW_END_PX = 40.0
NO_CORE = dataclasses.replace(DET, core_ratio=0.0)


def row_end_error(scene: RowScene, seed: int = 0, cfg: object = DET) -> float:
    col = window_column(scene, seed, cfg)
    assert col is not None, "no window"
    return abs(col - lane_centre_column(scene, INTR, scene.row_end_m))


@pytest.mark.parametrize("sky", ["far", "invalid"])
@pytest.mark.parametrize(
    ("offset", "yaw"), [(0.45, 22.0), (-0.45, -22.0), (0.45, -25.0), (-0.5, -20.0), (0.0, 25.0)]
)
def test_yawed_and_off_centre_aims_at_the_row_end(offset: float, yaw: float, sky: str) -> None:
    # Turned 22 deg left the lane's vanishing point is at cx + fx tan 22 deg + 0.5 =
    # 321.9 + 387.3 x 0.4040 + 0.5 = 478.9; 40 m ahead 0.45 m of offset moves the row end by
    # fx x 0.45 / 40 / cos^2 = 5 px. The far band on the wall the camera faces is much wider in
    # the image than the other one; the box centre follows it, the deep core does not.
    scene = NOISY.with_(lateral_offset_m=offset, yaw_deg=yaw, sky=sky, row_end_m=40.0)
    assert row_end_error(scene) <= ROW_END_PX


@pytest.mark.parametrize("sky", ["far", "invalid"])
def test_heading_for_the_near_wall_keeps_the_box(sky: str) -> None:
    # 0.45 m left of centre and turned 22 deg left (towards the left wall): the box centre is
    # the lane centre about 4 m ahead, further right than the core, the stronger correction
    # back to the centre line. It stays (the same window as without the core step), inside the
    # lane interval though 44 px from the row end 40 m away.
    scene = NOISY.with_(lateral_offset_m=-0.45, yaw_deg=22.0, sky=sky, row_end_m=40.0)
    assert window_column(scene) == window_column(scene, cfg=NO_CORE)
    assert_in_lane(scene)


def test_yawed_view_was_missed_without_the_core() -> None:
    scene = NOISY.with_(lateral_offset_m=0.45, yaw_deg=22.0, row_end_m=40.0)
    assert vanishing_column(scene, INTR) == pytest.approx(478.9, abs=0.1)
    assert lane_centre_column(scene, INTR, 40.0) == pytest.approx(473.9, abs=0.1)
    # The whole region's box centres 54 px left of the row end, its core 26 px.
    assert row_end_error(scene, cfg=NO_CORE) > ROW_END_PX
    assert row_end_error(scene) <= 30.0


@pytest.mark.parametrize("beyond", ["far", "invalid"])
@pytest.mark.parametrize("row_end", [100.0, 150.0])
def test_very_long_rows(row_end: float, beyond: str) -> None:
    # 150 m away the row end is the vanishing point to 1 px: turned 8 deg right,
    # cx - fx tan 8 deg + 0.5 = 321.9 - 54.4 + 0.5 = 268.0.
    scene = NOISY.with_(row_end_m=row_end, beyond=beyond, yaw_deg=-8.0, lateral_offset_m=0.3)
    assert vanishing_column(scene, INTR) == pytest.approx(268.0, abs=0.1)
    assert row_end_error(scene) <= ROW_END_PX


@pytest.mark.parametrize("sky", ["far", "invalid"])
def test_gap_beside_the_row_end(sky: str) -> None:
    # A 3 m missing vine from 2 m on in the left canopy, camera 0.4 m right of centre: through
    # the gap the next lane's end reads beyond range too, as deep as the row end. The row end's
    # core is open above (the lane between the canopy tops), the gap's is capped by canopy.
    scene = NOISY.with_(hole_boxes=((-1, 2.0, 5.0, 0.0, 1.5),), sky=sky, lateral_offset_m=0.4)
    assert row_end_error(scene) <= ROW_END_PX
    # Without the core step nor the open-above rule the merged box centres on the gap; the
    # open-above rule alone drops the gap's columns capped by the canopy over it, which
    # moves the box towards the row end (57-65 px off here) but not onto it: the core does.
    plain_box = dataclasses.replace(NO_CORE, drop_capped=False)
    assert row_end_error(scene, cfg=plain_box) > 80.0
    assert row_end_error(scene, cfg=NO_CORE) < row_end_error(scene, cfg=plain_box)


@pytest.mark.parametrize("seed", range(4))
def test_holes_around_the_row_end(seed: int) -> None:
    # Many large holes between 2 and 5 m, around the threshold distance (4 m): they merge with
    # the row end's far field, but its core stays the row end.
    scene = NOISY.with_(holes=10, hole_size_m=(0.5, 1.5), hole_distance_m=(2.0, 5.0))
    assert row_end_error(scene.with_(sky="far" if seed % 2 else "invalid"), seed) <= ROW_END_PX


@pytest.mark.parametrize("height", [0.8, 1.2])
def test_wide_spacing_lower_canopy_open_sky(height: float) -> None:
    # Rows 3.5 m apart, canopy 0.8-1.2 m, the sky far: a wide V of sky above a wide lane.
    scene = NOISY.with_(
        row_spacing_m=3.5, canopy_height_m=height, camera_height_m=0.45, sky="far", yaw_deg=10.0
    )
    assert row_end_error(scene) <= ROW_END_PX


@pytest.mark.parametrize(
    ("height", "pitch", "roll"), [(0.3, 0.0, 0.0), (1.2, 5.0, -5.0), (0.8, -5.0, 5.0)]
)
def test_mount_height_pitch_and_roll(height: float, pitch: float, roll: float) -> None:
    scene = NOISY.with_(
        camera_height_m=height, pitch_deg=pitch, roll_deg=roll, canopy_height_m=2.5, yaw_deg=12.0
    )
    assert row_end_error(scene) <= ROW_END_PX


@pytest.mark.parametrize("seed", range(4))
def test_washout_fragments_at_the_row_end_give_no_window(seed: int) -> None:
    # The low sun down the row blinds half the frame around the row end; a fifth of those pixels
    # still read (fragments), so 30 % of the frame stays valid and the far field is fragments.
    scene = NOISY.with_(washout=0.5, washout_keep=0.2, washout_at="row_end")
    depth, _ = render(scene, INTR, seed)
    det = detect_window(depth, DET, CONFIG.camera.max_depth_mm)
    assert (det.window, det.reason) == (None, "depth washed out")


@pytest.mark.parametrize(
    ("height", "offset", "yaw"),
    [(0.3, 0.0, 0.0), (0.3, 0.4, 0.0), (0.3, 0.0, 20.0), (0.3, -0.4, -15.0), (0.4, 0.0, 0.0),
     (0.4, 0.4, 0.0), (0.4, 0.0, 20.0), (0.4, -0.4, -15.0)],
)  # fmt: skip
def test_low_camera_under_the_canopy(height: float, offset: float, yaw: float) -> None:
    # The canopy starts 0.5 m up, above a camera 0.3-0.4 m high: between the trunks it sees
    # the next lanes' far ground in a band along the horizon across the whole image, and the
    # row end 20 m away is beyond range (8 m), no reading. That gap, between the walls' far
    # ends above the horizon, is far field (open_above_horizon): without it the window is one
    # wall's far end or a stretch of the band under the canopy.
    scene = NOISY.with_(
        camera_height_m=height,
        canopy_bottom_m=0.5,
        canopy_height_m=1.8,
        lateral_offset_m=offset,
        yaw_deg=yaw,
        holes=4,
    )
    assert_in_lane(scene, seed=3)


def test_low_camera_under_the_canopy_fooled_only_reading_far() -> None:
    scene = NOISY.with_(camera_height_m=0.3, canopy_bottom_m=0.5, canopy_height_m=1.8, holes=4)
    lo, hi = lane_interval(scene, INTR, NEAR_M, MARGIN_PX)
    col = window_column(scene, 3, dataclasses.replace(DET, open_above_horizon=False))
    assert col is not None and col > hi  # a stretch of the band under the right canopy
