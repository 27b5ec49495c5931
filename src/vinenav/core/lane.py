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
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from vinenav.core.camera import CameraMount, Intrinsics, level_rays, scaled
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


#: Per-size samplings kept (12 bytes per sampled pixel: ~2.4 MB each at the largest frame
#: and the default ``lane.downsample`` 8).
CACHE_SIZES = 4


@lru_cache(maxsize=CACHE_SIZES)
def _sampling(
    shape: tuple[int, int], intr: Intrinsics, cfg: LaneConfig, mount: CameraMount
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[slice, slice]]:
    """Per sampled pixel the lateral ray component x / z and the depths (mm) whose points
    lie in the range and height bands, as the band's lowest depth and its number of depths;
    and the sampling. Computed once per frame size, config and mount.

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
    count = np.maximum(hi_mm - lo_mm + 1, 0).astype(np.uint16)
    lo16 = lo_mm.astype(np.uint16)
    kx = np.ascontiguousarray(kx)
    for a in (kx, lo16, count):
        a.setflags(write=False)
    return kx, lo16, count, (rows, cols)


def estimate_lane(
    depth_mm: np.ndarray, cfg: LaneConfig, intrinsics: Intrinsics, mount: CameraMount
) -> LaneEstimate | None:
    """The walls' edge lines, or None when they are not seen well enough to fit them."""
    shape = (int(depth_mm.shape[0]), int(depth_mm.shape[1]))
    kx, lo_mm, count_mm, (rows, cols) = _sampling(shape, intrinsics, cfg, mount)
    sample = np.ascontiguousarray(depth_mm[rows, cols])
    # lo <= z <= hi in one comparison: below lo wraps round to a large number.
    keep = (sample - lo_mm) < count_mm
    zk = sample[keep] * 1e-3  # row-major, as np.nonzero would order them
    x = zk * kx[keep]
    left, right = x <= -cfg.min_wall_offset_m, x >= cfg.min_wall_offset_m
    n_left, n_right = int(np.count_nonzero(left)), int(np.count_nonzero(right))
    if n_left < cfg.min_points or n_right < cfg.min_points:
        return None
    p = cfg.inner_percentile
    z_ref = _percentile(zk, 50.0)
    zl, xl, zr, xr = zk[left], x[left], zk[right], x[right]
    slope = _common_slope(*_edge_slopes(zl, xl, zr, xr, p, cfg), cfg.max_slope_disagreement)
    if slope is not None:
        # Points moved along the walls' direction to z_ref, so the percentile is the edge there.
        xl = xl - slope * (zl - z_ref)
        xr = xr - slope * (zr - z_ref)
    # Inner edge = nearest the middle: the high end of the left points, the low end of the right.
    return LaneEstimate(_percentile(xl, p), _percentile(xr, 100.0 - p), z_ref, slope)


def _percentile(a: np.ndarray, q: float) -> float:
    """numpy's default (linear) percentile through one partition: np.percentile's overhead is
    most of this module's time at a few thousand points."""
    pos = (a.size - 1) * (q / 100.0)
    lo = int(math.floor(pos))
    hi = min(lo + 1, a.size - 1)
    part = np.partition(a, (lo, hi))
    return _between(float(part[lo]), float(part[hi]), pos - lo)


def _between(lo: float, hi: float, frac: float) -> float:
    """Linear interpolation between neighbouring order statistics (numpy's default)."""
    return lo + (hi - lo) * frac


#: Sort key spacing per depth bin: far more than any lateral offset (metres).
_BIN_KEY_M = 1000.0


def _edge_slopes(
    zl: np.ndarray, xl: np.ndarray, zr: np.ndarray, xr: np.ndarray, p: float, cfg: LaneConfig
) -> tuple[float | None, float | None]:
    """Slopes dx/dz of the left wall's inner edge (the ``p``-th percentile of its points' x
    per depth bin) and of the right wall's (the ``100 - p``-th): least-squares lines through
    the bins' edges against the bins' mean depths.

    One sort for both walls and all bins: keyed by bin, then x, a bin's left points (x <= -w)
    come before its right ones (x >= w). The few bins' order statistics and the lines are
    worked out in Python: a numpy call per bin or wall would cost more than the rest of
    the planner.
    """
    n_left = zl.size
    z = np.concatenate((zl, zr))
    bins = ((z - cfg.min_range_m) / cfg.bin_m).astype(np.int64)  # z >= min_range_m: floor
    groups = 2 * bins  # (bin, wall): 2 bin + 0 left, 2 bin + 1 right
    groups[n_left:] += 1
    counts = np.bincount(groups).tolist()
    sums = np.bincount(groups, weights=z).tolist()
    order = np.sort(bins * _BIN_KEY_M + np.concatenate((xl, xr)))
    picks: list[int] = []
    fracs: list[float] = []
    found: list[tuple[int, int, float]] = []  # (wall, bin, mean depth) of each full group
    first = 0
    for group, n in enumerate(counts):
        if n >= cfg.min_bin_points:
            wall, b = group & 1, group >> 1
            pos = (n - 1) * ((p if wall == 0 else 100.0 - p) / 100.0)
            lo = int(pos)
            picks += [first + lo, first + min(lo + 1, n - 1)]
            fracs.append(pos - lo)
            found.append((wall, b, sums[group] / n))
        first += n
    if len(found) < 3:
        return None, None
    values = order[picks].tolist()
    lines: tuple[list[float], list[float]] = ([], [])
    edges: tuple[list[float], list[float]] = ([], [])
    for i, (wall, b, zc) in enumerate(found):
        key = b * _BIN_KEY_M
        lines[wall].append(zc)
        edges[wall].append(_between(values[2 * i] - key, values[2 * i + 1] - key, fracs[i]))
    return _line_slope(lines[0], edges[0], cfg), _line_slope(lines[1], edges[1], cfg)


def _line_slope(z: list[float], x: list[float], cfg: LaneConfig) -> float | None:
    """Least-squares slope dx/dz through one wall's bins (in ascending depth); None with
    fewer than three bins or bins spanning less than two bin depths."""
    if len(z) < 3 or z[-1] - z[0] < 2 * cfg.bin_m:  # bins ascend, and so do their mean depths
        return None
    zm, xm = sum(z) / len(z), sum(x) / len(x)
    num = sum((a - zm) * (b - xm) for a, b in zip(z, x, strict=True))
    den = sum((a - zm) ** 2 for a in z)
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
