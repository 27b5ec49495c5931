"""The depth-window detector on hand-made frames: exact windows, every reason, mirror symmetry."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.core.camera import CameraMount, Intrinsics
from vinenav.core.control import control_law
from vinenav.core.detector import (
    _capped_columns,
    _row_weights,
    _topmost_pairs,
    detect_window,
    horizon_rows,
    robust_max,
)
from vinenav.core.frames import FrameError
from vinenav.core.settings import ControlConfig, DetectorConfig
from vinenav.synthetic.scenes import corridor_frame

CFG = DetectorConfig()
SHAPE = (480, 640)


def test_corridor_window_at_a_known_column() -> None:
    # Far field 80 x 80 at columns 400..479: centre 440, d = 440 - 320 = 120.
    depth = corridor_frame(SHAPE, [(400, 200, 80, 80)])
    det = detect_window(depth, CFG, 8000)
    assert det.reason == "window found"
    w = det.window
    assert w is not None
    assert (w.x, w.y, w.w, w.h, w.area) == (400, 200, 80, 80, 6400)
    assert w.d_px == 120.0
    # (120 / 320)^2 = 0.140625
    assert control_law(w.d_px, 640, ControlConfig()) == pytest.approx((0.859375, -0.140625))


def test_centred_window_drives_straight() -> None:
    depth = corridor_frame(SHAPE, [(280, 220, 80, 60)])
    det = detect_window(depth, CFG, 8000)
    assert det.window is not None and det.window.d_px == 0.0
    assert control_law(det.window.d_px, 640, ControlConfig()) == (1.0, 0.0)


def test_full_resolution_gives_the_same_window() -> None:
    depth = corridor_frame(SHAPE, [(100, 210, 90, 70)])
    det = detect_window(depth, dataclasses.replace(CFG, downsample=1), 8000)
    assert det.window is not None
    assert (det.window.x, det.window.w, det.window.d_px) == (100, 90, 145.0 - 320.0)


def test_largest_region_wins() -> None:
    depth = corridor_frame(SHAPE, [(40, 220, 60, 60), (440, 220, 100, 80)])
    det = detect_window(depth, CFG, 8000)
    assert det.window is not None and det.window.x == 440  # 8000 px beats 3600 px


def test_all_zero_frame() -> None:
    det = detect_window(np.zeros(SHAPE, np.uint16), CFG, 8000)
    assert (det.window, det.reason) == (None, "no valid depth")


def test_readings_beyond_max_depth_are_invalid() -> None:
    det = detect_window(np.full(SHAPE, 9000, np.uint16), CFG, 8000)
    assert det.reason == "no valid depth"


def test_all_far_frame_is_open_field() -> None:
    # Uniform depth: everything is beyond half the maximum, one region as wide as the frame.
    det = detect_window(np.full(SHAPE, 5000, np.uint16), CFG, 8000)
    assert (det.window, det.reason) == (None, "window too large")


def test_washed_out_frame() -> None:
    depth = corridor_frame(SHAPE, [(280, 220, 80, 60)])
    depth[:384] = 0  # 80 % of the rows saturated by sunlight
    det = detect_window(depth, CFG, 8000)
    assert (det.window, det.reason) == (None, "too little valid depth")


def test_far_field_only_in_the_sky() -> None:
    # Facing a hedge 1.5 m away with far sky above it: far field only above the horizon.
    depth = np.full(SHAPE, 1500, np.uint16)
    depth[:150] = 8000
    assert detect_window(depth, CFG, 8000).reason == "no far field"
    plain = dataclasses.replace(CFG, sky_cut=False)
    assert detect_window(depth, plain, 8000).reason == "window too large"


def test_window_too_small() -> None:
    # Four 40 x 40 far blobs: each 1600 px, under 1 % of 307200 px = 3072 px.
    rects = [(40, 250, 40, 40), (200, 250, 40, 40), (360, 250, 40, 40), (520, 250, 40, 40)]
    det = detect_window(corridor_frame(SHAPE, rects), CFG, 8000)
    assert (det.window, det.reason) == (None, "window too small")


def test_area_threshold_is_a_fraction_of_the_frame() -> None:
    # The same layout at half resolution is found or rejected alike.
    small = corridor_frame((240, 320), [(200, 100, 40, 40)], ring_px=4)
    det = detect_window(small, CFG, 8000)
    assert det.window is not None and det.window.area == 1600  # >= 768 = 1 % of 76800
    strict = dataclasses.replace(CFG, min_area_fraction=0.03)  # 2304 px
    assert detect_window(small, strict, 8000).reason == "window too small"


def test_step_into_far_field_is_a_canopy_hole() -> None:
    # A far patch framed directly by 1.5 m canopy (no depth gradient): seen through a hole.
    depth = corridor_frame(SHAPE, [(400, 200, 80, 80)], ring_px=0)
    assert detect_window(depth, CFG, 8000).reason == "far field only in canopy holes"
    paper = dataclasses.replace(CFG, min_border_ratio=0.0)
    assert detect_window(depth, paper, 8000).reason == "window found"


def test_hole_loses_to_the_row_end() -> None:
    depth = corridor_frame(SHAPE, [(300, 220, 60, 60)])
    depth[200:320, 20:140] = 7000  # a bigger far patch cut straight into near canopy
    det = detect_window(depth, CFG, 8000)
    assert det.window is not None and det.window.x == 300


def test_interior_region_preferred_over_one_cut_by_the_side_edge() -> None:
    depth = corridor_frame(SHAPE, [(0, 200, 160, 100), (300, 220, 60, 60)])
    det = detect_window(depth, CFG, 8000)
    assert det.window is not None and det.window.x == 300
    only_side = corridor_frame(SHAPE, [(0, 200, 160, 100)])
    det = detect_window(only_side, CFG, 8000)
    assert det.window is not None and det.window.x == 0


def yawed_region(deep_first: int) -> np.ndarray:
    """A far region (rows 200..279, columns 280..519, centre 400: d = +80 px) seen yawed: a
    wide band on one wall at 3000 mm, the far end (100 columns from ``deep_first``) at 4800 mm
    with, inside it, 60 columns reading nothing (beyond range, rows 200..259), framed by a
    2300 mm ring (the lane at the threshold distance) on 1500 mm canopy. The maximum is 4800
    (1.4 % of the valid pixels): threshold 2400, and the core is what reads >= 0.9 x 4800 =
    4320 or nothing inside the region."""
    depth = np.full(SHAPE, 1500, np.uint16)
    depth[192:288, 272:528] = 2300
    depth[200:280, 280:520] = 3000
    depth[200:280, deep_first : deep_first + 100] = 4800
    depth[200:260, deep_first + 20 : deep_first + 80] = 0
    return depth


def test_window_columns_are_the_deep_core() -> None:
    # The far end on the outer side: core columns 420..519, centre 470, d = +150 px, the same
    # way as the box's +80 and further: the window is the core (the box lags the heading).
    det = detect_window(yawed_region(420), CFG, 8000)
    assert det.window is not None
    assert (det.window.x, det.window.w, det.window.d_px) == (420, 100, 150.0)
    box = detect_window(yawed_region(420), dataclasses.replace(CFG, core_ratio=0.0), 8000).window
    assert box is not None and (box.x, box.w, box.d_px) == (280, 240, 80.0)


def test_box_further_out_than_the_core_stays() -> None:
    # The far end on the inner side: core centre 330, d = +10 px, a weaker turn than the box's
    # +80 (off centre and heading for the near wall, the box is the lane centre a few metres
    # ahead): the box stays.
    det = detect_window(yawed_region(280), CFG, 8000)
    assert det.window is not None
    assert (det.window.x, det.window.w, det.window.d_px) == (280, 240, 80.0)


@pytest.mark.parametrize(("columns", "reason"), [(160, "depth washed out"), (96, "window found")])
def test_ground_zone_washout(columns: int, reason: str) -> None:
    # The ground zone is the mask rows from int(0.65 x 120) = 78 on (image rows 313..477).
    # Blinding its left 160 columns takes 40 of its 160 mask columns: 25 % > 20 %, washed out;
    # 96 columns take 24 of 160 = 15 %, still a frame to read.
    # The test is off by default (a sunlit patch on the ground leaves the row end readable):
    # set at 0.2, as it was.
    depth = corridor_frame(SHAPE, [(280, 220, 80, 60)])
    depth[300:, :columns] = 0
    on = dataclasses.replace(CFG, washout_invalid_fraction=0.2)
    assert detect_window(depth, on, 8000).reason == reason
    assert detect_window(depth, CFG, 8000).reason == "window found"


def test_invalid_pixels_are_never_far() -> None:
    depth = corridor_frame(SHAPE, [(400, 200, 80, 80)])
    # A third of the frame invalid above the ground zone: does not join or move the window
    # (in the ground zone, rows >= 312, it would mean sunlight washout).
    depth[:312, :200] = 0
    det = detect_window(depth, CFG, 8000)
    assert det.window is not None and (det.window.x, det.window.w) == (400, 80)


def test_single_hot_pixels_do_not_move_the_threshold() -> None:
    depth = corridor_frame(SHAPE, [(400, 200, 80, 80)])
    depth[300:303, 10:13] = 7900  # speckle: the plain maximum would set the threshold at 3950
    det = detect_window(depth, CFG, 8000)
    assert det.window is not None and (det.window.x, det.window.y) == (400, 200)


def test_robust_max_ignores_the_top_percent() -> None:
    values = np.concatenate([np.full(990, 3000), np.full(10, 9000)]).astype(np.uint16)
    # 3000 mm lies in the 32 mm bin [2976, 3008): the upper edge is returned.
    assert robust_max(values, 99.0) == 3008
    assert robust_max(values, 100.0) == 9000


@pytest.mark.parametrize(
    ("depth", "message"),
    [
        (np.zeros((4, 4), np.float32), "depth frame must be uint16 millimetres, got float32"),
        (np.zeros((4, 4, 3), np.uint16), r"depth frame must be H x W, got shape \(4, 4, 3\)"),
        ([[0, 1], [2, 3]], "depth frame must be a numpy array, got list"),
    ],
)
def test_wrong_input(depth: object, message: str) -> None:
    with pytest.raises(FrameError, match=message):
        detect_window(depth, CFG, 8000)  # type: ignore[arg-type]


# Mirror symmetry on a 4-pixel block grid (the default downsampling), so that the mirrored
# frame's samples are exactly the original's, reversed.
@st.composite
def corridor_frames(draw: st.DrawFn) -> np.ndarray:
    x = draw(st.integers(0, 150))
    w = draw(st.integers(2, 160 - x))
    y = draw(st.integers(50, 110))
    h = draw(st.integers(2, 120 - y))
    coarse = corridor_frame((120, 160), [(x, y, w, h)], ring_px=draw(st.integers(0, 3)))
    noise = draw(st.integers(0, 2**31))
    coarse = coarse + np.random.default_rng(noise).integers(0, 50, coarse.shape).astype(np.uint16)
    return np.repeat(np.repeat(coarse, 4, axis=0), 4, axis=1)


@settings(max_examples=60, deadline=None)
@given(depth=corridor_frames())
def test_mirrored_frame_negates_d_and_angular(depth: np.ndarray) -> None:
    det = detect_window(depth, CFG, 8000)
    mirrored = detect_window(np.ascontiguousarray(depth[:, ::-1]), CFG, 8000)
    assert mirrored.reason == det.reason
    if det.window is None:
        assert mirrored.window is None
        return
    assert mirrored.window is not None
    assert mirrored.window.d_px == -det.window.d_px
    linear, angular = control_law(det.window.d_px, 640, ControlConfig())
    linear_m, angular_m = control_law(mirrored.window.d_px, 640, ControlConfig())
    assert (linear_m, angular_m) == (linear, -angular)


# ---------------------------------------------------------------------------------------------
# The horizon, the open band and washout fragments


def test_horizon_rows_from_the_mount() -> None:
    intr = Intrinsics()  # fx = fy = 387.342, cx = 321.911, cy = 236.759
    level = horizon_rows(640, 480, intr, CameraMount())
    assert level == pytest.approx(np.full(640, intr.cy))
    # Looking up 10 deg moves the horizon down by fy tan(10 deg) = 387.342 x 0.176327 = 68.30.
    up = horizon_rows(640, 480, intr, CameraMount(pitch_deg=10.0))
    assert up == pytest.approx(np.full(640, intr.cy + 68.299), abs=1e-3)
    # Right side down 5 deg: one focal length right of cx (kx = 1) the horizon is fy tan(5 deg)
    # = 33.888 px higher; at cx it stays at cy.
    rolled = horizon_rows(640, 480, intr, CameraMount(roll_deg=5.0))
    u = np.arange(640)
    assert rolled == pytest.approx(intr.cy - (u - intr.cx) / intr.fx * 33.888, abs=1e-3)
    # Without intrinsics or mount: horizon_row_fraction of the height.
    assert horizon_rows(640, 480, None, None) == pytest.approx(np.full(640, 240.0))


def beyond_range_frame() -> np.ndarray:
    # Two walls' far ends (columns 200..299 and 340..439, rows 200..239, 7 m) and between them
    # no reading: the row end beyond range, seen above the horizon (row 240 without a mount).
    depth = corridor_frame(SHAPE, [(200, 200, 100, 40), (340, 200, 100, 40)])
    depth[200:240, 300:340] = 0
    return depth


def test_no_reading_above_the_horizon_joins_the_walls_far_ends() -> None:
    depth = beyond_range_frame()
    det = detect_window(depth, CFG, 8000)
    # The gap joins the two ends: one region, columns 200..439, centre 320, d = 0. Its area:
    # 2 x 4000 px of readings and the gap's 40 x 40 px less its last mask row (image row 237,
    # whose cell below, row 241, reads): 8000 + 1600 - 10 x 16 = 9440.
    assert det.window is not None
    assert (det.window.x, det.window.w, det.window.area, det.window.d_px) == (200, 240, 9440, 0.0)
    # Only readings as far field (the paper): two regions of 4000 px, one wall's end wins.
    off = dataclasses.replace(CFG, open_above_horizon=False)
    det = detect_window(depth, off, 8000)
    assert det.window is not None and det.window.w == 100


def test_a_dead_sensor_column_is_not_range() -> None:
    # The same gap, but its columns read nothing all the way down (a dead band, like the
    # D435i's left edge): under the horizon (mask rows 60..119) they are all gaps, more than
    # half, so their gaps above count for nothing and the two ends stay apart.
    depth = beyond_range_frame()
    depth[200:, 300:340] = 0
    det = detect_window(depth, CFG, 8000)
    assert det.window is not None and det.window.w == 100


def test_a_lone_gap_is_no_range() -> None:
    # Single invalid pixels above the horizon (every 8th pixel of the mask grid, each with a
    # reading below it) are speckle, not the sky: the window stays the far rectangle.
    depth = corridor_frame(SHAPE, [(400, 200, 80, 80)])
    depth[193:240:8, 1::8] = 0
    det = detect_window(depth, CFG, 8000)
    assert det.window is not None and (det.window.x, det.window.w) == (400, 80)


def test_fragmented_far_field_is_washed_out() -> None:
    # Far readings on every other mask cell of every other mask row (runs of one cell) over
    # rows 200..399: 50 x 80 = 4000 far cells in 4000 runs (one cell each), more than half of
    # the cells in runs shorter than 2: sunlight fragments, not a row end.
    depth = np.full(SHAPE, 1500, dtype=np.uint16)
    depth[201:400:8, 1::8] = 7000
    assert detect_window(depth, CFG, 8000).reason == "depth washed out"
    off = dataclasses.replace(CFG, washout_fragments=False)
    assert detect_window(depth, off, 8000).reason == "window too small"


def test_a_far_patch_open_above_is_no_hole() -> None:
    # The same far patch as a canopy hole (framed directly by 1.5 m canopy at its sides and
    # below), but with no reading above it (sky, beyond range): a hole is capped by the wall
    # it is cut into, the row end is open above. The cell over its top (mask row 49, image
    # row 197) reads nothing in all its columns: the row end, columns 400 .. 479, d = 120.
    depth = corridor_frame(SHAPE, [(400, 200, 80, 80)], ring_px=0)
    assert detect_window(depth, CFG, 8000).reason == "far field only in canopy holes"
    depth[:200, 400:480] = 0
    det = detect_window(depth, CFG, 8000)
    assert det.reason == "window found" and det.window is not None
    assert (det.window.x, det.window.w, det.window.d_px) == (400, 80, 120.0)


def test_the_sky_reading_nothing_is_not_too_little_depth() -> None:
    # Mask grid (every 4th row and column from 1): 120 x 160 cells. No reading in rows 0 .. 239
    # (the sky: mask rows 0 .. 59) nor in columns 0 .. 279 (a dead band: mask columns 0 .. 69):
    # 60 x 90 = 5400 of 19200 cells read, 0.28 < 0.3. Under the horizon (row 240, mask rows
    # 60 .. 119) 5400 of 60 x 160 = 9600 read, 0.5625 >= 0.55: the window is found.
    no_band = dataclasses.replace(CFG, open_above_horizon=False)
    depth = corridor_frame(SHAPE, [(400, 300, 80, 60)])
    depth[:240], depth[:, :280] = 0, 0
    det = detect_window(depth, no_band, 8000)
    assert det.reason == "window found" and det.window is not None
    assert (det.window.x, det.window.w, det.window.d_px) == (400, 80, 120.0)
    strict = dataclasses.replace(no_band, min_ground_valid_fraction=0.6)
    assert detect_window(depth, strict, 8000).reason == "too little valid depth"
    # Dead to column 319 (mask columns 0 .. 79): 80 / 160 = 0.5 under the horizon, too little.
    depth[:, :320] = 0
    assert detect_window(depth, no_band, 8000).reason == "too little valid depth"
    # Without the sky cut the horizon is not known: the whole frame's share decides.
    plain = dataclasses.replace(no_band, sky_cut=False)
    depth = corridor_frame(SHAPE, [(400, 300, 80, 60)])
    depth[:240], depth[:, :280] = 0, 0
    assert detect_window(depth, plain, 8000).reason == "too little valid depth"


def test_a_sky_of_scattered_far_readings_is_no_washout() -> None:
    # The sky reading far: scattered values about the range limit, some beyond max_depth_mm
    # (invalid), some just under it. Over rows 0 .. 191 (the sky cut: 10 % of the height above
    # the horizon at row 240 is 192) every other mask cell of every other mask row reads 7000:
    # 24 x 80 = 1920 one-cell runs, fragments. They lie above the cut, so only the row end
    # counts for the washout test: the window at columns 400 .. 479 (d = 120) is found.
    depth = corridor_frame(SHAPE, [(400, 200, 80, 80)])
    depth[:192] = 9000  # beyond max_depth_mm: no reading
    depth[1:192:8, 1::8] = 7000
    det = detect_window(depth, CFG, 8000)
    assert det.reason == "window found" and det.window is not None
    assert (det.window.x, det.window.w, det.window.d_px) == (400, 80, 120.0)


def test_far_field_under_a_near_surface_leaves_the_window() -> None:
    # A low camera under the canopy: the row end (columns 300..339, rows 200..279, 7 m, open
    # above: no reading over it) joins, along the horizon, the next lanes seen between the
    # trunks (columns 340..499, rows 160..279, 7 m) under the canopy's underside (1.5 m
    # everywhere else). Sky cut off, so the frame's own rows decide. Mask grid (4, offset 1):
    # row end = mask columns 75..84, 20 cells tall (mask rows 50..69); trunk view = columns
    # 85..124, 30 cells tall (rows 40..69), one region. Robust maximum 7000, threshold 3500.
    depth = np.full(SHAPE, 1500, dtype=np.uint16)
    depth[:200, 300:340] = 0
    depth[200:280, 300:340] = 7000
    depth[160:280, 340:500] = 7000
    no_sky = dataclasses.replace(CFG, sky_cut=False)
    # The region hole test instead (drop_capped off) takes the whole region for a hole (40
    # of its 50 columns capped, its border mostly 1500 < 0.7 x 3500): the row end is lost.
    region_test = dataclasses.replace(no_sky, drop_capped=False)
    assert detect_window(depth, region_test, 8000).reason == "far field only in canopy holes"
    # Without either: the profile keeps columns >= 0.5 x 30 = 15 cells tall, all 50, so the
    # window spans 300..499 (core = box), centre 400, d = +80.
    plain = dataclasses.replace(region_test, min_border_ratio=0.0)
    det = detect_window(depth, plain, 8000)
    assert det.window is not None
    assert (det.window.x, det.window.w, det.window.d_px) == (300, 200, 80.0)
    # With it: above the trunk view's columns read 1500 (< 3500) in every mask row 0..39, so
    # they are dropped; the row end's 10 x 20 cells (3200 px >= 3072) remain: x 300, w 40,
    # d = 300 + 20 - 320 = 0; the rows stay the region's (mask 40..69: y 160, h 120).
    det = detect_window(depth, no_sky, 8000)
    assert det.reason == "window found" and det.window is not None
    w = det.window
    assert (w.x, w.y, w.w, w.h, w.d_px) == (300, 160, 40, 120, 0.0)


def test_capped_columns_need_two_readings_under_the_threshold_above() -> None:
    # A region in rows 4..5 of columns 0..5 (threshold 3500); above each column (rows 0..3):
    # col 0: 1500 in rows 0, 1 (a pair) -> capped; col 1: 1500 in rows 2, 3 (the pair just
    # above the top) -> capped; col 2: one 1500 (a flying pixel) -> open; col 3: nothing
    # (sky) -> open; col 4: 1500, gap, 1500 (no two adjacent) -> open; col 5: 1500 in rows
    # 0, 1 over far readings (an underside that reads far, seen obliquely) -> capped.
    sub = np.full((6, 6), 7000, dtype=np.uint16)
    sub[:4, 0] = [1500, 1500, 7000, 7000]
    sub[:4, 1] = [7000, 7000, 1500, 1500]
    sub[:4, 2] = [7000, 1500, 7000, 7000]
    sub[:4, 3] = 0
    sub[:4, 4] = [7000, 1500, 0, 1500]
    sub[:4, 5] = [1500, 1500, 7000, 7000]
    # Topmost pairs as rows - r (6 - r): col 0 pair at row 0 -> 6, col 1 at row 2 -> 4,
    # col 5 at row 0 -> 6; the region's top row 4 has weight 2, so capped needs >= 4.
    weight = _row_weights(sub.shape)
    cap = _topmost_pairs((sub[:4] > 0) & (sub[:4] <= 3500), weight)
    assert cap.tolist() == [6, 4, 0, 0, 0, 6]
    capped = _capped_columns(cap, weight, np.ones((2, 6), bool), 0, 4)
    assert capped.tolist() == [True, True, False, False, False, True]
    # A region whose top is the image's first row has nothing above: open.
    assert not _capped_columns(cap, weight, np.ones((6, 6), bool), 0, 0).any()
