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
    lie in the range and height bands; and the sampling. Computed once per frame size,
    config and mount.

    A pixel's ray has height h + z (sin p - ky cos p) above the ground, linear in z, so each
    band is an interval of z and a pixel's test is two integer comparisons.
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
    lo_mm = np.clip(np.ceil(lo * 1000.0), 1, 65535).astype(np.uint16)
    hi_mm = np.clip(np.floor(hi * 1000.0), 0, 65535).astype(np.uint16)
    for a in (kx, lo_mm, hi_mm):
        a.setflags(write=False)
    return kx, lo_mm, hi_mm, (rows, cols)


def estimate_lane(
    depth_mm: np.ndarray, cfg: LaneConfig, intrinsics: Intrinsics, mount: CameraMount
) -> LaneEstimate | None:
    """The walls' edge lines, or None when they are not seen well enough to fit them."""
    shape = (int(depth_mm.shape[0]), int(depth_mm.shape[1]))
    kx, lo_mm, hi_mm, (rows, cols) = _sampling(shape, intrinsics, cfg, mount)
    sample = depth_mm[rows, cols]
    r, c = np.nonzero((sample >= lo_mm) & (sample <= hi_mm))
    zk = sample[r, c] * 1e-3
    x = zk * kx[r, c]
    left, right = x <= -cfg.min_wall_offset_m, x >= cfg.min_wall_offset_m
    if np.count_nonzero(left) < cfg.min_points or np.count_nonzero(right) < cfg.min_points:
        return None
    p = cfg.inner_percentile
    z_ref = _percentile(zk, 50.0)
    slope = _common_slope(
        _edge_slope(zk[left], x[left], p, cfg),
        _edge_slope(zk[right], x[right], 100.0 - p, cfg),
        cfg.max_slope_disagreement,
    )
    # Points moved along the walls' direction to z_ref, so the percentile is the edge there.
    xs = x if slope is None else x - slope * (zk - z_ref)
    # Inner edge = nearest the middle: the high end of the left points, the low end of the right.
    return LaneEstimate(_percentile(xs[left], p), _percentile(xs[right], 100.0 - p), z_ref, slope)


def _percentile(a: np.ndarray, q: float) -> float:
    """numpy's default (linear) percentile through one partition: np.percentile's overhead is
    most of this module's time at a few thousand points."""
    pos = (a.size - 1) * (q / 100.0)
    lo = int(math.floor(pos))
    hi = min(lo + 1, a.size - 1)
    part = np.partition(a, (lo, hi))
    return float(part[lo] + (part[hi] - part[lo]) * (pos - lo))


#: Sort key spacing per depth bin: far more than any lateral offset (metres).
_BIN_KEY_M = 1000.0


def _edge_slope(z: np.ndarray, x: np.ndarray, q: float, cfg: LaneConfig) -> float | None:
    """Slope dx/dz of one wall's inner edge: a line through its per-depth-bin percentiles.

    One sort for all bins (by bin, then x), vectorised order statistics and a closed-form
    least-squares slope: per-bin numpy calls would cost more than the rest of the planner.
    """
    bins = ((z - cfg.min_range_m) / cfg.bin_m).astype(np.int64)  # z >= min_range_m: floor
    counts = np.bincount(bins)
    full = np.flatnonzero(counts >= cfg.min_bin_points)
    if full.size < 3:
        return None
    xs = np.sort(bins * _BIN_KEY_M + x) - np.repeat(np.arange(counts.size), counts) * _BIN_KEY_M
    n = counts[full]
    first = (np.cumsum(counts) - counts)[full]
    # Linear interpolation between order statistics, as numpy's default percentile.
    pos = (n - 1) * (q / 100.0)
    lo = pos.astype(np.int64)
    hi = np.minimum(lo + 1, n - 1)
    edge = xs[first + lo] + (xs[first + hi] - xs[first + lo]) * (pos - lo)
    zc = np.bincount(bins, weights=z)[full] / n
    if zc[-1] - zc[0] < 2 * cfg.bin_m:  # bins ascend, and so do their mean depths
        return None
    zd = zc - zc.mean()
    return float(np.dot(zd, edge - edge.mean()) / np.dot(zd, zd))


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
