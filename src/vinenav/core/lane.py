"""Lane centring from the near-field depth: where the middle between the canopy walls lies.

Valid depth pixels (u, v, z) on a downsampled grid are back-projected as in the obstacle
check, with the camera's mount (``camera.mount``: height h, pitch, roll): lateral
x = (u - cx) z / fx (right positive), height above the ground
h + z sin(pitch) - (v - cy) z / fy cos(pitch), the ray first rotated about the optical axis
back to level when the camera is rolled. Points between ``min_range_m`` and
``max_range_m`` deep and between ``min_height_m`` and ``max_height_m`` high are canopy,
trunks or posts. Those more than ``min_wall_offset_m`` left of the camera's optical axis are
the left wall, those as far right the right wall; nearer the axis lie an obstacle in the lane
or the row end, not walls (the robot must not swerve round what the obstacle stop handles).
Each wall's inner edge is the ``inner_percentile`` of its points' distance towards the middle
(a percentile, so that single leaves sticking into the lane do not count). The lane centre
ahead is the mean of the two edges, in metres right of the camera's optical axis.

Heading error shows up too: turned left by theta, the walls a distance z ahead appear
shifted right by z tan(theta), so steering towards the measured centre is a pure-pursuit
step towards the lane centre a few metres ahead.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from vinenav.core.camera import CameraMount, Intrinsics, level_rays, scaled
from vinenav.core.last_sampling import LastSampling
from vinenav.core.settings import LaneConfig


@dataclass(frozen=True)
class LaneEstimate:
    """The walls' inner edges (m right of the optical axis) about ``range_m`` ahead."""

    left_m: float
    right_m: float
    range_m: float
    #: tan of the heading error from the walls' edge lines (> 0 turned left: the walls run off
    #: to the right); None when the two walls' lines disagree (sparse canopy, gaps).
    slope: float | None = None

    @property
    def centre_m(self) -> float:
        """The lane centre ``range_m`` ahead, right of the optical axis."""
        return (self.left_m + self.right_m) / 2.0

    @property
    def width_m(self) -> float:
        return self.right_m - self.left_m

    def centre_at(self, z_m: float) -> float:
        """The lane centre ``z_m`` ahead, moved along the walls from ``range_m`` (without a
        slope, the centre at ``range_m``: a pure-pursuit target that far ahead)."""
        if self.slope is None:
            return self.centre_m
        return self.centre_m + (z_m - self.range_m) * self.slope


#: Per-size samplings kept (~40 bytes per sampled pixel: ~4 MB each at the largest frame and
#: the default ``lane.downsample`` 8, and a table of 12 bytes per mm of ``max_range_m``).
CACHE_SIZES = 4
#: One past the largest uint16 depth: "no depth" for a threshold.
_NO_MM = 65536
#: Sort key spacing per depth bin: far more than any lateral offset (metres).
_BIN_KEY_M = 1000.0


@dataclass(frozen=True)
class _Sampling:
    """The sampled pixels whose rays can meet the range and height bands, flat in the frame:
    first those that can be left-wall points, then those that can be right-wall points (each
    in row-major order, as np.nonzero would order them; a pixel can be both only when
    ``min_wall_offset_m`` is 0), then the rest. Per pixel the band as its lowest depth (mm)
    and its number of depths (``band_lo``, ``band_count``: 0 for the second copy of a pixel
    that is both, so that it counts once), and for the wall candidates the depths that make
    it a wall point (``wall_lo``, ``wall_count``) and its ray's x / z (``kx``). Per depth in
    mm, the depth bin doubled (``bin_group``) and the bin's sort key (``bin_key``)."""

    index: np.ndarray
    band_lo: np.ndarray
    band_count: np.ndarray
    n_left: int
    wall_lo: np.ndarray
    wall_count: np.ndarray
    kx: np.ndarray
    bin_group: np.ndarray
    bin_key: np.ndarray


def _band(
    shape: tuple[int, int], intr: Intrinsics, cfg: LaneConfig, mount: CameraMount
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[slice, slice]]:
    """Per sampled pixel the lateral ray component x / z and the depths (mm) whose points
    lie in the range and height bands, as the band's lowest depth and its number of depths;
    and the sampling.

    A pixel's ray has height h + z (sin p - ky cos p) above the ground, linear in z, so each
    band is an interval of z and a pixel's test is one integer subtraction and comparison.
    """
    rows_px, cols_px = shape
    frame = scaled(intr, cols_px, rows_px)
    step = cfg.downsample
    rows, cols = slice(step // 2, rows_px, step), slice(step // 2, cols_px, step)
    kx, ky = level_rays(frame, np.arange(rows_px)[rows], np.arange(cols_px)[cols], mount.roll_deg)
    height_m = mount.height_m
    pitch = math.radians(mount.pitch_deg)
    rise = math.sin(pitch) - ky * math.cos(pitch)  # metres of height per metre of depth
    lo = np.full(ky.shape, cfg.min_range_m)
    hi = np.full(ky.shape, cfg.max_range_m)
    for target, is_min in ((cfg.min_height_m, True), (cfg.max_height_m, False)):
        with np.errstate(divide="ignore", invalid="ignore"):
            z_at = (target - height_m) / rise  # depth where the ray crosses that height
        # Above the minimum / below the maximum: beyond z_at when rising towards it, else before.
        beyond = rise > 0 if is_min else rise < 0
        flat_ok = (height_m >= target) if is_min else (height_m <= target)
        lo = np.where(beyond, np.maximum(lo, z_at), lo)
        hi = np.where(~beyond & (rise != 0), np.minimum(hi, z_at), hi)
        hi = np.where((rise == 0) & (not flat_ok), -1.0, hi)
    lo_mm = np.clip(np.ceil(lo * 1000.0), 1, 65535).astype(np.int64)
    hi_mm = np.clip(np.floor(hi * 1000.0), 0, 65535).astype(np.int64)
    # lo <= z <= hi as (z - lo) mod 2^16 < hi - lo + 1 (0 where hi < lo: none); lo >= 1, so
    # the count fits a uint16.
    count = np.maximum(hi_mm - lo_mm + 1, 0)
    return np.ascontiguousarray(kx), lo_mm, count, (rows, cols)


def _first_depth(kx: np.ndarray, is_wall: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """Per pixel the least depth (mm, 1 to 65535; :data:`_NO_MM`: none) whose point
    ``is_wall`` says is a wall point, by bisection: the point's x = (z mm * 1e-3) * kx is
    monotonic in z, and ``is_wall`` must hold from some depth on (the estimate computes x
    exactly so, so the threshold decides exactly as the comparison of x would)."""
    lo = np.ones(kx.shape, np.int64)
    hi = np.full(kx.shape, _NO_MM, np.int64)
    while True:
        open_ = lo < hi
        if not open_.any():
            return lo
        mid = (lo + hi) // 2
        ok = is_wall(mid.astype(np.float64) * 1e-3 * kx)
        hi = np.where(open_ & ok, mid, hi)
        lo = np.where(open_ & ~ok, mid + 1, lo)


@lru_cache(maxsize=CACHE_SIZES)
def _make_sampling(
    shape: tuple[int, int], intr: Intrinsics, cfg: LaneConfig, mount: CameraMount
) -> _Sampling:
    kx, lo_mm, count, (rows, cols) = _band(shape, intr, cfg, mount)
    cols_px = shape[1]
    r = np.arange(shape[0])[rows]
    c = np.arange(cols_px)[cols]
    flat = (r[:, None] * cols_px + c[None, :]).reshape(-1)
    kx, lo_mm, count = kx.reshape(-1), lo_mm.reshape(-1), count.reshape(-1)
    hi_mm = lo_mm + count - 1
    w = cfg.min_wall_offset_m
    # A wall point: x <= -w (left) or x >= w (right), as a least depth per pixel where x
    # moves towards that side with depth; elsewhere x keeps its sign (a depth is > 0), and
    # the test is the same at every depth.
    walls = []
    for sign, is_wall in ((-1.0, lambda x: x <= -w), (1.0, lambda x: x >= w)):
        first = _first_depth(kx, is_wall)
        still = (kx * sign) <= 0  # x does not move towards this side
        first = np.where(still, np.where(is_wall(kx * 1e-3), 1, _NO_MM), first)
        wall_lo = np.maximum(lo_mm, first)
        walls.append((wall_lo, np.maximum(hi_mm - wall_lo + 1, 0) * (count > 0)))
    (left_lo, left_n), (right_lo, right_n) = walls
    in_band = np.flatnonzero(count > 0)
    left = in_band[left_n[in_band] > 0]
    right = in_band[right_n[in_band] > 0]
    rest = in_band[(left_n[in_band] == 0) & (right_n[in_band] == 0)]
    order = np.concatenate((left, right, rest))
    band_count = count[order]
    band_count[left.size : left.size + right.size][left_n[right] > 0] = 0  # counted as left
    wall_lo = np.concatenate((left_lo[left], right_lo[right]))
    wall_count = np.concatenate((left_n[left], right_n[right]))
    top = int(hi_mm[in_band].max()) + 1 if in_band.size else 1
    bins = ((np.arange(top) * 1e-3 - cfg.min_range_m) / cfg.bin_m).astype(np.int64)
    out = _Sampling(
        index=flat[order],
        band_lo=lo_mm[order].astype(np.uint16),
        band_count=band_count.astype(np.uint16),
        n_left=int(left.size),
        wall_lo=np.minimum(wall_lo, 65535).astype(np.uint16),
        wall_count=np.minimum(wall_count, 65535).astype(np.uint16),
        kx=np.concatenate((kx[left], kx[right])),
        bin_group=2 * bins,
        bin_key=bins * _BIN_KEY_M,
    )
    for a in (out.index, out.band_lo, out.band_count, out.wall_lo, out.wall_count, out.kx):
        a.setflags(write=False)
    for a in (out.bin_group, out.bin_key):
        a.setflags(write=False)
    return out


#: The last call's sampling (see :mod:`vinenav.core.last_sampling`).
_LAST: LastSampling[LaneConfig, _Sampling] = LastSampling(_make_sampling)


def estimate_lane(
    depth_mm: np.ndarray, cfg: LaneConfig, intrinsics: Intrinsics, mount: CameraMount
) -> LaneEstimate | None:
    """The walls' edge lines, or None when they are not seen well enough to fit them."""
    shape = (int(depth_mm.shape[0]), int(depth_mm.shape[1]))
    s = _LAST.get(shape, intrinsics, cfg, mount)
    z = depth_mm.reshape(-1)[s.index]
    # lo <= z <= hi in one comparison: below lo wraps round to a large number.
    wall = (z[: s.wall_lo.size] - s.wall_lo) < s.wall_count
    n_left = int(np.count_nonzero(wall[: s.n_left]))  # the left wall's candidates come first
    at = np.flatnonzero(wall)
    n_right = at.size - n_left
    if n_left < cfg.min_points or n_right < cfg.min_points:
        return None
    p = cfg.inner_percentile
    # The median depth of all points in the bands, in mm (x * 1e-3 keeps the order).
    kept = z[(z - s.band_lo) < s.band_count]
    lo_mm, hi_mm, frac = _order_pair(kept, (kept.size - 1) * 0.5)
    z_ref = _between(int(lo_mm) * 1e-3, int(hi_mm) * 1e-3, frac)
    zw = z[at]  # the left wall's points, then the right wall's (row-major each)
    zm = zw * 1e-3
    x = zm * s.kx[at]
    left, right = _edge_slopes(zw, zm, x, n_left, s, p, cfg)
    slope = _common_slope(left, right, cfg.max_slope_disagreement)
    if slope is not None:
        # Points moved along the walls' direction to z_ref, so the percentile is the edge there.
        x = x - slope * (zm - z_ref)
    # Inner edge = nearest the middle: the high end of the left points, the low end of the right.
    return LaneEstimate(
        _percentile(x[:n_left], p), _percentile(x[n_left:], 100.0 - p), z_ref, slope
    )


def _percentile(a: np.ndarray, q: float) -> float:
    """numpy's default (linear) percentile through one partition: np.percentile's overhead is
    most of this module's time at a few thousand points."""
    lo_v, hi_v, frac = _order_pair(a, (a.size - 1) * (q / 100.0))
    return _between(float(lo_v), float(hi_v), frac)


def _order_pair(a: np.ndarray, pos: float) -> tuple[Any, Any, float]:
    """The order statistics of ``a`` at floor(``pos``) and the next rank (the same at the last
    one), and the fraction between: one single-rank partition and the minimum above it (a
    partition at two ranks costs twice one)."""
    lo = int(pos)  # pos >= 0
    part = np.partition(a, lo)
    hi_v = part[lo + 1 :].min() if lo + 1 < a.size else part[lo]
    return part[lo], hi_v, pos - lo


def _between(lo: float, hi: float, frac: float) -> float:
    """Linear interpolation between neighbouring order statistics (numpy's default)."""
    return lo + (hi - lo) * frac


def _edge_slopes(
    z_mm: np.ndarray,
    z: np.ndarray,
    x: np.ndarray,
    n_left: int,
    s: _Sampling,
    p: float,
    cfg: LaneConfig,
) -> tuple[float | None, float | None]:
    """Slopes dx/dz of the left wall's inner edge (the ``p``-th percentile of its points' x
    per depth bin) and of the right wall's (the ``100 - p``-th): least-squares lines through
    the bins' edges against the bins' mean depths. ``z_mm``, ``z`` (m) and ``x`` hold the
    left wall's points, then the right wall's (``n_left`` left ones).

    One sort for both walls and all bins: keyed by bin, then x, a bin's left points (x <= -w)
    come before its right ones (x >= w). The few bins' order statistics and the lines are
    worked out in Python: a numpy call per bin or wall would cost more than the rest of
    the planner.
    """
    mm = z_mm.astype(np.intp)  # (numpy converts any other index array on each use)
    groups = s.bin_group[mm]  # (bin, wall): 2 bin + 0 left, 2 bin + 1 right
    groups[n_left:] += 1
    counts = np.bincount(groups).tolist()
    sums = np.bincount(groups, weights=z).tolist()
    order = np.sort(s.bin_key[mm] + x)
    picks: list[int] = []
    fracs: list[float] = []
    found: list[tuple[int, int, float]] = []  # (wall, bin, mean depth) of each full group
    share = (p / 100.0, (100.0 - p) / 100.0)
    least = cfg.min_bin_points
    first = 0
    pick, frac, find = picks.append, fracs.append, found.append
    for group, n in enumerate(counts):
        if n >= least:
            wall = group & 1
            pos = (n - 1) * share[wall]
            lo = int(pos)
            pick(first + lo)
            pick(first + (lo + 1 if lo + 1 < n else n - 1))
            frac(pos - lo)
            find((wall, group >> 1, sums[group] / n))
        first += n
    if len(found) < 3:
        return None, None
    values = order[picks].tolist()
    lines: tuple[list[float], list[float]] = ([], [])
    edges: tuple[list[float], list[float]] = ([], [])
    for i, (wall, b, zc) in enumerate(found):
        key = b * _BIN_KEY_M
        lines[wall].append(zc)
        lo_v, hi_v = values[2 * i] - key, values[2 * i + 1] - key
        edges[wall].append(lo_v + (hi_v - lo_v) * fracs[i])  # _between, inline
    return _line_slope(lines[0], edges[0], cfg), _line_slope(lines[1], edges[1], cfg)


def _line_slope(z: list[float], x: list[float], cfg: LaneConfig) -> float | None:
    """Least-squares slope dx/dz through one wall's bins (in ascending depth); None with
    fewer than three bins or bins spanning less than two bin depths."""
    if len(z) < 3 or z[-1] - z[0] < 2 * cfg.bin_m:  # bins ascend, and so do their mean depths
        return None
    zm, xm = sum(z) / len(z), sum(x) / len(x)
    # One loop for both sums, in the order (and with the operations) of two sum() calls.
    num = den = 0.0
    for a, b in zip(z, x, strict=True):
        num += (a - zm) * (b - xm)
        den += (a - zm) ** 2
    return num / den


def _common_slope(left: float | None, right: float | None, tolerance: float) -> float | None:
    """The walls are parallel: their mean slope if both exist and agree within ``tolerance``."""
    if left is None or right is None or abs(left - right) > tolerance:
        return None
    return (left + right) / 2.0


def centring_rad_s(estimate: LaneEstimate | None, cfg: LaneConfig) -> float:
    """The angular term (REP 103: > 0 turns left) towards the lane centre ``lookahead_m`` ahead."""
    if estimate is None or cfg.gain_rad_s_per_m == 0.0:
        return 0.0
    centre = estimate.centre_at(cfg.lookahead_m)
    offset = min(max(centre, -cfg.max_offset_m), cfg.max_offset_m)
    return -cfg.gain_rad_s_per_m * offset  # centre to the right (offset > 0): turn right
