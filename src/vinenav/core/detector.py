"""Depth-window detector: the paper's Algorithm 1, made robust.

Steps (paper in brackets, our changes after the dash):

1. [normalise] far/near threshold = ``far_ratio`` x the frame's maximum valid depth
   - the maximum is a high percentile (``max_percentile``), so a few noisy pixels cannot move
   it; invalid pixels (0, or beyond ``max_depth_mm``) never count and never set the maximum.
2. [threshold] binary far-field mask - built on every ``downsample``-th row and column: the
   window is tens of pixels wide, so a 4x coarser mask changes its centre by at most 2 px and
   makes the detector ~10x faster.
3. - sky cut: far pixels more than ``sky_margin_fraction`` of the height above the horizon are
   dropped. When the sky reads far it joins the row end through the V between the canopy tops,
   and the bounding box then centres on that V's widest part (at the image top), not on the row
   end. Close to the horizon the V is narrow and centred on the vanishing point, so nothing is
   lost there. The horizon is the camera's: from the intrinsics and the mount (pitch and roll,
   the planner's estimate) when given, a tilted line; else ``horizon_row_fraction``.
   - open band: between the cut and the horizon, no reading (with none below it either, and
   not in a column that reads nothing under the horizon, a dead band of the sensor) is far
   field (``open_above_horizon``): the row end beyond range or the sky over the lane. Without
   it a row end beyond range leaves only the walls' far ends, apart, and a low camera's view
   under the canopy, and the window is one wall's end.
   - washout: a far field of fragments (mean run along the mask rows under 2 cells) is sunlight
   washout (``washout_fragments``); the ground-zone test (``washout_invalid_fraction``) is off
   by default, since a sunlit patch on the ground leaves the row end readable.
4. [contours, largest region, area threshold] - connected regions with their pixel counts
   (the area is the region's, not its rectangle's, so a thin diagonal streak stays small).
   - open above (``drop_capped``): the row end is open above in its columns (no wall stands
   over the lane's far end in its own column; above it lie the sky, range's end or what stands
   at the row end, farther still). A region's column with two readings under
   ``min_border_ratio`` x the threshold anywhere above its top cell is seen under or through
   a nearer surface (the next lanes
   between the trunks under the canopy a low camera looks under, a canopy hole): such columns
   are dropped from the region where it also holds open columns (they joined the row end along
   the horizon), and regions framed from above in every column (or without any reading) come
   after regions open above.
   - framed regions (and all regions with ``drop_capped`` off) whose border is largely much
   nearer than the threshold (``min_border_ratio``) are holes in the canopy seen through a
   near wall: the real row end is reached by depth growing smoothly along the row, so its
   border lies just under the threshold all round. Regions cut by the left or right image
   edge (gaps in the near canopy open the view into the next lane) are taken only when no
   interior region qualifies.
5. - column profile: the window spans only the region's columns that are at least
   ``column_profile`` of its tallest column. Far field seen low through the trunks (or through a
   gap that merged with the row end) adds short columns at the sides; the row end is the tall
   part between the canopies.
6. - a region wider than ``max_width_fraction`` of the frame (after 5) is open field (no row),
   not a row end.
7. - core: within the region, the columns that read deepest (``core_ratio`` of the maximum) or
   nothing are the row end itself; the core replaces the box where it turns the robot the same
   way and harder (or the region holds several cores).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from vinenav.core.camera import CameraMount, Intrinsics, scaled
from vinenav.core.frames import check_depth
from vinenav.core.settings import DetectorConfig
from vinenav.core.types import Detection, Window

# Reasons are stable strings: the ROS node, the simulator report and the tests match them.
NO_VALID = "no valid depth"
TOO_LITTLE_VALID = "too little valid depth"
NO_FAR = "no far field"
TOO_SMALL = "window too small"
TOO_LARGE = "window too large"
HOLES_ONLY = "far field only in canopy holes"
WASHED_OUT = "depth washed out"
FOUND = "window found"

# Depth histogram bin for the robust maximum (mm). 32 mm is below the sensor's noise at 2 m.
_BIN_SHIFT = 5
# Share of a region's border nearer than min_border_ratio x threshold that makes it a hole.
_HOLE_NEAR_SHARE = 0.25
# A region is a hole only when the cell above it reads near in this share of its columns.
_HOLE_CAPPED_SHARE = 0.5
# A core (row end beyond range or deepest) shorter than this many mask rows is noise.
_MIN_CORE_ROWS = 2
# How much a core column that is open all the way up outweighs one capped by canopy.
_OPEN_ABOVE_WEIGHT = 3.0
# Washout leaves fragments: a far field whose runs along the mask rows are on average shorter
# than this many cells is washed out (a real row end is one solid region, runs of tens of
# cells; speckle and flying pixels add a few one-cell runs at most).
_FRAGMENT_RUN = 2
# The valid share is judged under the horizon only when at least this many mask rows lie
# there (a camera looking at the sky has no ground to judge).
_MIN_GROUND_ROWS = 8
# A column with more than this share of no reading below the horizon is a dead band of the
# sensor (the D435i's left edge, an invalid stripe), not range: its gaps above are not far.
_DEAD_COLUMN_SHARE = 0.5


def horizon_rows(
    width: int,
    height: int,
    intr: Intrinsics | None,
    mount: CameraMount | None,
    cfg: DetectorConfig | None = None,
) -> np.ndarray:
    """Per image column (float64, pixel centres), the row of the horizon.

    With the intrinsics and the mount: a level ray makes the unrolled down component
    tan(pitch) (pitch > 0 looks up, so the horizon moves down the image); rolled by r (right
    side down), kx sin r + ky cos r = tan(pitch) gives ky = (tan(pitch) - kx sin r) / cos r,
    so the horizon rises to the right. Without them: ``horizon_row_fraction`` of the height."""
    if intr is None or mount is None:
        fraction = (cfg or DetectorConfig()).horizon_row_fraction
        return np.full(width, fraction * height)
    if (intr.width, intr.height) != (width, height):
        intr = scaled(intr, width, height)
    roll = math.radians(mount.roll_deg)
    kx = (np.arange(width, dtype=np.float64) - intr.cx) / intr.fx
    ky = (math.tan(math.radians(mount.pitch_deg)) - kx * math.sin(roll)) / math.cos(roll)
    rows: np.ndarray = intr.cy + intr.fy * ky
    return rows


def robust_max(values: np.ndarray, percentile: float) -> int:
    """The ``percentile``-th percentile of positive uint16 ``values`` (mm), to 32 mm bins.

    A histogram is linear time, unlike a sort, and exact enough for a threshold.
    """
    hist = np.bincount(values >> _BIN_SHIFT, minlength=1)
    cum = np.cumsum(hist)
    rank = percentile / 100.0 * (cum[-1] - 1)
    idx = int(np.searchsorted(cum, rank, side="right"))
    if idx < hist.size - 1:  # below the top bin, whose upper edge may lie above the maximum
        return (idx + 1) << _BIN_SHIFT
    return min((idx + 1) << _BIN_SHIFT, int(values.max()))


def robust_max_of(sub: np.ndarray, valid: np.ndarray, cfg: DetectorConfig) -> int:
    """The frame's robust maximum valid depth (mm).

    The percentile comes from every other row of the mask grid: thousands of pixels are
    plenty for a percentile, it halves the cost, and (whole rows) it keeps the detector exactly
    mirror-symmetric."""
    rows, mask = sub[::2], valid[::2]
    n = int(np.count_nonzero(mask))
    if n == 0:
        rows, mask = sub, valid
        n = int(np.count_nonzero(mask))
        if n == 0:
            return 0
    # robust_max's histogram answer without the histogram (a fifth of the time): the
    # cumulative count first exceeds the rank p (n - 1) in the 32 mm bin of the order
    # statistic at floor(p (n - 1)), so one partition finds that bin, and the maximum lies in
    # the part above it. The invalid readings become 0, below (or equal to) every valid one:
    # the valid order statistics follow them (cheaper than picking the valid ones out).
    values = (rows * mask).reshape(-1)
    k = values.size - n + int(cfg.max_percentile / 100.0 * (n - 1))
    part = np.partition(values, k)
    idx = int(part[k]) >> _BIN_SHIFT
    top = int(part[k:].max())
    if idx < top >> _BIN_SHIFT:  # below the top bin, whose upper edge may lie above the maximum
        return (idx + 1) << _BIN_SHIFT
    return min((idx + 1) << _BIN_SHIFT, top)


def far_threshold(sub: np.ndarray, valid: np.ndarray, cfg: DetectorConfig) -> int:
    """Depth (mm) above which a valid pixel is far field."""
    return int(cfg.far_ratio * robust_max_of(sub, valid, cfg))


def detect_window(
    depth_mm: np.ndarray,
    cfg: DetectorConfig,
    max_depth_mm: int,
    intr: Intrinsics | None = None,
    mount: CameraMount | None = None,
) -> Detection:
    """Find the row-end window in an H x W uint16 depth frame (mm, 0 = invalid).

    ``intr`` and ``mount`` (both or neither) place the horizon for the sky cut; without them
    it is the row ``horizon_row_fraction`` of the height."""
    depth_mm = check_depth(depth_mm, dtypes=(np.uint16,))
    height, width = depth_mm.shape
    s = max(1, min(cfg.downsample, height // 8, width // 8))
    # One sample per s x s block, taken near the block's centre (not its corner) so that the
    # window's centre column carries no s/2 bias.
    o = (s - 1) // 2
    # One contiguous copy: every later pass over the mask grid reads it, not a strided view.
    sub = np.ascontiguousarray(depth_mm[o::s, o::s])
    # In (0, max_depth_mm] in one comparison: 0 wraps round to 65535.
    valid = (sub - np.uint16(1)) < min(max_depth_mm, 65535)
    n_valid = int(np.count_nonzero(valid))
    if n_valid == 0:
        return Detection(None, NO_VALID)
    sky = None
    if cfg.sky_cut:
        sky = _sky_geometry(
            sub.shape,
            s,
            o,
            height,
            _frame_intrinsics(intr, width, height),
            mount,
            cfg.horizon_row_fraction,
            cfg.sky_margin_fraction,
        )
    if not _enough_valid(valid, n_valid, sky, cfg):
        return Detection(None, TOO_LITTLE_VALID)
    if cfg.washout_invalid_fraction < 1.0:
        # The ground just ahead always reads (it is near and textured); sunlight that blinds
        # the stereo pair takes it out in patches, leaving only fragments of the far field.
        ground = valid[int(cfg.washout_row_fraction * sub.shape[0]) :]
        if ground.size and ground.size - np.count_nonzero(ground) > (
            cfg.washout_invalid_fraction * ground.size
        ):
            return Detection(None, WASHED_OUT)

    top = robust_max_of(sub, valid, cfg)
    thr = int(cfg.far_ratio * top)
    far = (sub > thr) & valid
    if sky is not None:
        if sky.keep is None:  # a level horizon: one slice
            far[: sky.top] = False
        else:
            far &= sky.keep
    # Judged under the sky cut: a sky that reads far reads scattered values around the range
    # limit, fragments of valid depth that say nothing about sunlight on the row.
    if cfg.washout_fragments and _fragmented(far, cfg.min_area_fraction * far.size):
        return Detection(None, WASHED_OUT)
    if sky is not None and cfg.open_above_horizon and sky.band_hi > sky.band_lo:
        far[sky.band_lo : sky.band_hi] |= _open_band(valid, sky)
    # Grana's block-based labelling is ~3x faster than the default on these masks.
    n, labels, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(
        far.view(np.uint8), 8, cv2.CV_32S, cv2.CCL_GRANA
    )
    if n <= 1:
        return Detection(None, NO_FAR)

    min_area = cfg.min_area_fraction * height * width
    areas = stats[1:, cv2.CC_STAT_AREA] * (s * s)
    big = np.flatnonzero(areas >= min_area) + 1
    if big.size == 0:
        return Detection(None, TOO_SMALL)
    # The row end lies between two canopy walls; a far region cut by the image's side edge is
    # more likely a gap in the near canopy, so interior regions come first, largest first.
    x0, x1 = stats[big, cv2.CC_STAT_LEFT], stats[big, cv2.CC_STAT_LEFT] + stats[big, 2]
    side = (x0 == 0) | (x1 >= sub.shape[1])
    # Per region: its cells in its box grown by one cell (the hole test's border ring), and
    # which of its columns lie under a nearer surface (drop_capped). A region open above in
    # some column comes before one framed from above in all (a view under or through a wall).
    cells: dict[int, tuple[np.ndarray, np.ndarray | None, bool]] = {}
    # Per column, the topmost pair of near readings, as rows - r (0: none).
    weight = _row_weights(sub.shape)
    cap = None
    if cfg.drop_capped and cfg.min_border_ratio > 0:
        # Only pairs above some region cell count: rows down to the lowest region bottom,
        # the columns the regions span.
        bottom = int((stats[big, cv2.CC_STAT_TOP] + stats[big, cv2.CC_STAT_HEIGHT]).max())
        c0, c1 = int(x0.min()), int(x1.max())
        # A surface clearly in front: readings under min_border_ratio x the threshold (a
        # wall at about the threshold's distance reads either side of it in noise).
        near_mm = int(cfg.min_border_ratio * thr)
        cap = np.zeros(sub.shape[1], weight.dtype)
        part = sub[:bottom, c0:c1]
        cap[c0:c1] = _topmost_pairs((part - np.uint16(1)) < near_mm - 1, weight[:, c0:c1])

    def region_cells(label: int) -> tuple[np.ndarray, np.ndarray | None, bool]:
        if label not in cells:
            bx, by, bw, bh = (int(v) for v in stats[label, :4])
            y0, x0 = max(0, by - 1), max(0, bx - 1)
            grown = labels[y0 : by + bh + 1, x0 : bx + bw + 1] == label
            capped, framed = None, False
            if cap is not None:
                inner = grown[by - y0 : by - y0 + bh, bx - x0 : bx - x0 + bw]
                capped = _capped_columns(cap, weight, inner, bx, by)
                # A region of no readings only (the open band) shows no range: last too.
                framed = bool(capped.all()) or not (inner & valid[by : by + bh, bx : bx + bw]).any()
            cells[label] = (grown, capped, framed)
        return cells[label]

    order = big[np.lexsort((-areas[big - 1], side))]

    def candidates() -> Iterator[int]:
        # Regions open above in that order, then the framed ones (found lazily: the first
        # region is usually taken, and the others' cells are never needed).
        framed = []
        for label in order:
            if cap is not None and region_cells(int(label))[2]:
                framed.append(int(label))
            else:
                yield int(label)
        yield from framed

    mid2 = width / s  # twice the image centre column on the mask grid
    reason = TOO_SMALL
    for label in candidates():
        area = int(areas[label - 1])
        bx, by, bw, bh = (int(v) for v in stats[label, :4])
        y0, x0 = max(0, by - 1), max(0, bx - 1)
        grown, capped, is_framed = region_cells(int(label))
        inner = grown[by - y0 : by - y0 + bh, bx - x0 : bx - x0 + bw]
        full_x = bx
        cols = _count_down(inner)
        # Every column under a nearer reading (is_framed): the region hole test decides.
        # Columns under a nearer surface are seen under or through it; where the region also
        # holds columns open above (the row end), they are dropped.
        if capped is not None and not is_framed and capped.any():
            cols[capped] = 0
            if int(cols.sum()) * (s * s) < min_area:
                reason = HOLES_ONLY if reason == TOO_SMALL else reason
                continue
        if cfg.column_profile > 0:
            bx, bw = _column_span(cols, bx, cfg.column_profile)
        elif capped is not None and not is_framed:
            keep = np.flatnonzero(cols)
            bx, bw = full_x + int(keep[0]), int(keep[-1] - keep[0] + 1)
        if bw * s > cfg.max_width_fraction * width:
            reason = TOO_LARGE
            continue
        if (
            cfg.min_border_ratio > 0
            and (is_framed or not cfg.drop_capped)
            and _is_hole(sub, valid, grown, (full_x, by, inner.shape[1], bh), thr, cfg)
        ):
            reason = HOLES_ONLY if reason == TOO_SMALL else reason
            continue
        if cfg.core_ratio > 0:
            mask = inner[:, bx - full_x : bx - full_x + bw]
            cx, cw, runs = _core_span(sub, mask, (bx, by, bw, bh), cfg, top)
            # Doubled centres relative to the image centre, in mask columns.
            box_d, core_d = 2 * bx + bw - mid2, 2 * cx + cw - mid2
            # One core: it replaces the box only where it turns the robot the same way and
            # harder. The box centre lags the heading of a yawed camera; where it lies further
            # out (off centre, heading for the near wall) it is the lane centre a few metres
            # ahead, the stronger correction, and stays (taking the core always sends more
            # starts of the kinematic closed loop into the wall). Several cores: the region
            # merged with a gap's view into the next lane, and the box is no aim at all.
            if runs > 1 or (box_d * core_d > 0 and abs(core_d) > abs(box_d)):
                bx, bw = cx, cw
        x, w = bx * s, min(bw * s, width - bx * s)
        y, h = by * s, min(bh * s, height - by * s)
        d_px = x + w / 2.0 - width / 2.0
        return Detection(Window(x, y, w, h, area, d_px), FOUND)
    return Detection(None, reason)


def _enough_valid(valid: np.ndarray, n_valid: int, sky: _Sky | None, cfg: DetectorConfig) -> bool:
    """True when at least ``min_valid_fraction`` of the frame reads, or (the horizon known:
    ``sky``) at least ``min_ground_valid_fraction`` of the rows below it in every column.

    The sky gives no reading by nature: pitched up with the sky reading nothing, half the
    frame is without a reading, and speckle and a dead band at the side take the rest under
    the threshold; the ground and the canopy under the horizon still read. Sunlight that
    blinds the sensor takes out the part under the horizon too."""
    if n_valid >= cfg.min_valid_fraction * valid.size:
        return True
    if sky is None or sky.ground_lo >= valid.shape[0] - _MIN_GROUND_ROWS:
        return False
    below = valid[sky.ground_lo :]
    return int(np.count_nonzero(below)) >= cfg.min_ground_valid_fraction * below.size


def _fragmented(far: np.ndarray, min_cells: float) -> bool:
    """True when at least ``min_cells`` far cells exist and most of them are fragments: the
    far field's runs along the rows are on average shorter than ``_FRAGMENT_RUN`` cells."""
    total = int(np.count_nonzero(far))
    if total < min_cells:
        return False
    runs = int(np.count_nonzero(far[:, 1:] > far[:, :-1])) + int(np.count_nonzero(far[:, 0]))
    return runs * _FRAGMENT_RUN > total


@dataclass(frozen=True)
class _Sky:
    """Where the sky cut and the open band lie on the mask grid (per camera pose: cached)."""

    top: int  # mask rows above this are cut in every column
    keep: np.ndarray | None  # the cells kept by the cut, None when it is the slice at ``top``
    band_lo: int  # the open band (between the cut and the horizon) lies in these mask rows
    band_hi: int
    band: np.ndarray  # (band_hi - band_lo, columns): the band's cells
    ground_lo: int  # mask rows from here down lie below the horizon in every column


def _frame_intrinsics(intr: Intrinsics | None, width: int, height: int) -> Intrinsics | None:
    if intr is None or (intr.width, intr.height) == (width, height):
        return intr
    return scaled(intr, width, height)


@lru_cache(maxsize=16)
def _sky_geometry(
    shape: tuple[int, int],
    s: int,
    o: int,
    height: int,
    intr: Intrinsics | None,
    mount: CameraMount | None,
    horizon_row_fraction: float,
    margin_fraction: float,
) -> _Sky:
    """The sky cut and open band for one camera pose. Mask row i holds image row o + i s; a
    cell is cut when above the horizon less the margin, in the band when below that and
    above the horizon."""
    rows, cols = shape
    if intr is None or mount is None:
        horizon = np.full(cols, horizon_row_fraction * height)
    else:
        horizon = horizon_rows(intr.width, intr.height, intr, mount)[o::s][:cols]
    first = np.clip(np.ceil((horizon - margin_fraction * height - o) / s), 0, rows).astype(np.intp)
    # The band needs the row below each of its cells (a gap counts with one under it).
    last = np.clip(np.ceil((horizon - o) / s), 0, rows - 1).astype(np.intp)
    r = np.arange(rows)[:, None]
    keep = None if first.min() == first.max() else r >= first[None, :]
    lo, hi = int(first.min()), max(int(first.min()), int(last.max()))
    band = (r[lo:hi] >= first[None, :]) & (r[lo:hi] < last[None, :])
    return _Sky(int(first.min()), keep, lo, hi, band, min(rows - 1, int(last.max())))


def _open_band(valid: np.ndarray, sky: _Sky) -> np.ndarray:
    """The band's cells with no reading: beyond range or sky, seen over the lane, so far field.

    A lone gap (speckle) is no evidence: a cell counts only with no reading below it too. A
    column mostly without a reading under the horizon is a dead band of the sensor."""
    lo, hi = sky.band_lo, sky.band_hi
    gap = ~(valid[lo:hi] | valid[lo + 1 : hi + 1]) & sky.band
    below = valid.shape[0] - sky.ground_lo
    dead = _count_down(valid[sky.ground_lo :]) < (1.0 - _DEAD_COLUMN_SHARE) * below
    if dead.any():
        gap &= ~dead[None, :]
    return gap


def _topmost_pairs(below: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Per column, the topmost pair of vertically adjacent cells of ``below`` (near readings,
    in the mask grid's top rows), rows r and r + 1, as the grid's
    rows - r (``weight``: :func:`_row_weights`); 0 where there is none."""
    rows = below.shape[0]
    if rows < 2:
        return np.zeros(below.shape[1], weight.dtype)
    pairs = below[:-1] & below[1:]
    weight = weight[: rows - 1]
    if weight.dtype == np.uint8:
        return (weight * pairs.view(np.uint8)).max(axis=0)  # type: ignore[no-any-return]
    return (weight * pairs).max(axis=0)  # type: ignore[no-any-return]


def _capped_columns(
    cap: np.ndarray, weight: np.ndarray, region: np.ndarray, x: int, y: int
) -> np.ndarray:
    """Per column of a region (``region``: its cells in its box at ``x``, ``y``), True when a
    nearer surface lies above it: two vertically adjacent readings clearly nearer than the far
    threshold (under ``min_border_ratio`` x it) somewhere above the column's top cell
    (``cap``: :func:`_topmost_pairs`, the topmost pair
    lies above the top when any does; ``weight``: :func:`_row_weights` of the grid).

    The row end is open above: no wall ever stands over the lane's far end in its own column
    (the walls' bearings bracket it at every distance); above it lie the sky, range's end, or
    what stands at the row end, farther still. Far field under a nearer surface is seen under
    or through it: the next lanes between the trunks under a canopy a low camera looks under
    (up past the canopy's underside, which seen obliquely reads far too, and the sky cut), a
    hole in the near wall. Such views join the row end's region along the horizon and widen
    or move its window. Two readings: a lone flying pixel in the sky is no surface."""
    bh, bw = region.shape
    w = weight[y : y + bh, x : x + bw]  # rows - r
    top = (w * region.view(np.uint8) if w.dtype == np.uint8 else w * region).max(axis=0)
    # The top row t has weight rows - t; the pair at r lies above it when r <= t - 2.
    # No overflow: the weights fit their dtype with 2 to spare (_row_weights).
    return cap[x : x + bw] >= top + 2  # type: ignore[no-any-return]


@lru_cache(maxsize=4)
def _row_weights(shape: tuple[int, int]) -> np.ndarray:
    """rows - r per cell of a ``shape`` grid (uint8 where it fits, for speed)."""
    rows, cols = shape
    dtype = np.uint8 if rows <= 253 else np.uint32
    return np.ascontiguousarray(np.broadcast_to((rows - np.arange(rows))[:, None], shape), dtype)


def _column_span(cols: np.ndarray, x: int, fraction: float) -> tuple[int, int]:
    """(x, w) of a region's columns (``cols``: its cell count per column of its box, which
    starts at column ``x``) that hold at least ``fraction`` of its tallest column.

    Far field seen low through the trunks, or through a gap merged with the region, adds short
    columns at the sides; the row end is the tall part between the canopies."""
    keep = np.flatnonzero(cols >= max(1.0, fraction * cols.max()))
    return x + int(keep[0]), int(keep[-1] - keep[0] + 1)


def _best_run(keep: np.ndarray, weight: np.ndarray) -> tuple[int, int, int]:
    """[start, end) of the run of True in ``keep`` (at least one) with the largest sum of
    ``weight``, and the number of runs."""
    idx = np.flatnonzero(keep)
    cut = np.flatnonzero(idx[1:] - idx[:-1] > 1)
    if cut.size == 0:  # one run: the usual case
        return int(idx[0]), int(idx[-1]) + 1, 1
    starts = idx[np.concatenate(([0], cut + 1))]
    ends = idx[np.concatenate((cut, [idx.size - 1]))] + 1
    total = np.concatenate(([0.0], np.cumsum(weight)))
    best = int(np.argmax(total[ends] - total[starts]))
    return int(starts[best]), int(ends[best]), int(starts.size)


def _core_span(
    sub: np.ndarray,
    mask: np.ndarray,
    box: tuple[int, int, int, int],
    cfg: DetectorConfig,
    top: int,
) -> tuple[int, int, int]:
    """(x, w, runs) of the deepest part of the region, the row end itself, and how many
    separate runs of core columns the region holds (``mask``: the region's cells in ``box``).

    The far region is bounded by the threshold contour on the two walls; seen yawed or from
    off centre, one wall's far band is much wider in the image than the other's, so the box's
    centre leaves the row end. Within the region's outline (each row filled between its first
    and last far pixel) the row end is what reads deepest or nothing at all (beyond range,
    sky): its columns are those with at least ``column_profile`` of the tallest such column.
    Without such a core the region's own span stands."""
    bx, by, bw, bh = box
    cols = slice(bx, bx + bw)
    # Each row's first and last far pixel (a row without any, outside the profiled columns,
    # gets an empty span).
    first = np.where(mask.any(axis=1), mask.argmax(axis=1), bw)
    last = bw - 1 - mask[:, ::-1].argmax(axis=1)
    col = np.arange(bw)
    inside = (col >= first[:, None]) & (col <= last[:, None])
    deep_thr = int(cfg.core_ratio * top)
    # Deep or no reading in one comparison: 0 wraps round to 65535, and readings beyond
    # max_depth_mm (also no reading) lie above the threshold anyway.
    deep = (sub[: by + bh, cols] - np.uint16(1)) >= deep_thr - 1
    height = _count_down(deep[by:] & inside)
    tallest = int(height.max())
    if tallest < _MIN_CORE_ROWS:
        return bx, bw, 0
    keep = height >= max(1.0, cfg.column_profile * tallest)
    weight = height
    if by > 0:
        # A gap in the near canopy shows the next lane's end beside the row end, as deep; the
        # row end is open above (sky or far field up the lane between the canopy tops), the
        # view through a gap is capped by the canopy over it.
        weight = height * (1.0 + _OPEN_ABOVE_WEIGHT / by * _count_down(deep[:by]))
    # The run of kept columns that holds the most core pixels, open above first.
    start, end, runs = _best_run(keep, weight)
    return bx + start, end - start, runs


def _count_down(mask: np.ndarray) -> np.ndarray:
    """Per column, the number of True pixels (OpenCV's column sum: ~4x numpy's)."""
    if mask.shape[0] == 0:
        return np.zeros(mask.shape[1], np.int32)
    sums: np.ndarray = cv2.reduce(mask.view(np.uint8), 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S)
    return sums.reshape(-1)


def _is_hole(
    sub: np.ndarray,
    valid: np.ndarray,
    grown: np.ndarray,
    box: tuple[int, int, int, int],
    thr: int,
    cfg: DetectorConfig,
) -> bool:
    """True when much of the region's valid border is far nearer than the threshold and the
    near wall caps it (``grown``: the region's cells in its ``box`` grown by one cell)."""
    bx, by, bw, bh = box
    y0, x0 = max(0, by - 1), max(0, bx - 1)
    y1, x1 = y0 + grown.shape[0], x0 + grown.shape[1]
    region = grown.view(np.uint8)
    ring = (cv2.dilate(region, _KERNEL) > region) & valid[y0:y1, x0:x1]
    border = sub[y0:y1, x0:x1][ring]
    if border.size == 0:
        return False  # surrounded by invalid depth only: no evidence either way
    # A hole is framed by the near wall it is cut into; the row end's border is the lane at the
    # threshold distance all round. A quarter of the border far too near marks a hole.
    near = cfg.min_border_ratio * thr
    if np.count_nonzero(border < near) <= _HOLE_NEAR_SHARE * border.size:
        return False
    # A hole is cut into the wall, so the wall caps it: over most of its columns the cell just
    # above the region reads near. The row end is open above (sky, beyond range, far field
    # up the lane), also where trunks or the canopy tops of a camera above the canopy frame
    # its sides and bottom with near readings.
    inner = grown[by - y0 : by - y0 + bh, bx - x0 : bx - x0 + bw]
    tops = inner.argmax(axis=0) + by - 1
    cols = np.arange(bx, bx + bw)
    inside = tops >= 0
    above = np.zeros(bw, bool)
    r, c = tops[inside], cols[inside]
    above[inside] = valid[r, c] & (sub[r, c] < near)
    return bool(np.count_nonzero(above) >= _HOLE_CAPPED_SHARE * bw)


_KERNEL = np.ones((3, 3), np.uint8)
