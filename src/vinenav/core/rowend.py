"""Row-end detection: how far ahead the lane's canopy walls end, and one event per row.

Valid depth pixels on a downsampled grid are back-projected with the camera's mount (as in
:mod:`vinenav.core.lane`; the ray first rotated back to level when the camera is rolled):
per metre of depth z a pixel's ray rises ``sin(pitch) - ky cos(pitch)``, runs
``cos(pitch) + ky sin(pitch)`` forward and ``kx`` to the right. Points between
``min_height_m`` and ``max_height_m`` above the ground, within ``max_lateral_m`` of the
camera's centre line and between ``min_range_m`` and ``max_range_m`` ahead of the base
footprint centre are canopy, trunks or posts, if the pixel below reads within
``agree_fraction`` of the same depth: a surface does, a lone noisy reading (stereo noise on
something far beyond the range, which grows with the square of its distance) does not.
Each band is an interval of z per pixel, so a pixel's test is two integer comparisons (the
intervals are computed once per frame size, config and mount).

Each side (left and right of the optical axis) is followed from its nearest canopy outwards
in steps of ``bin_m``: a step with at least ``min_bin_points`` points holds canopy, and an
empty stretch of ``max_gap_m`` or more ends the wall (shorter ones are holes in the canopy).
A side whose canopy reaches within ``max_gap_m`` of ``max_range_m`` continues beyond what
the depth sees. The lane continues while either side does (turned towards one wall, the
robot sees that wall end where it leaves the view; the other one runs on); otherwise its
end is the farther of the two sides' ends, each the ``end_percentile`` of the forward
distances of its last metre of canopy (the depth noise spreads the last leaves forward and
back; the maximum would follow the noise).

:class:`RowEndTracker` turns the per-frame estimate into a state with hysteresis: the row end
is declared (``event``, once) when the walls end within ``trigger_m`` on ``min_frames``
frames in a row, and re-armed only when they are seen continuing beyond ``release_m`` on as
many frames: the next row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from vinenav.core.camera import CameraMount, Intrinsics, level_rays, scaled
from vinenav.core.settings import RowEndConfig
from vinenav.core.types import RowEnd


@dataclass(frozen=True)
class WallSight:
    """One frame's view of the walls: where they end, or whether they continue."""

    #: Distance ahead of the base footprint centre to the walls' end (None: not ended).
    end_m: float | None
    #: The walls reach the far end of the range: they continue beyond what the depth sees.
    continues: bool

    @property
    def seen(self) -> bool:
        return self.continues or self.end_m is not None


NOT_SEEN = WallSight(None, False)
CONTINUES = WallSight(None, True)

#: Per-size samplings kept (~20 bytes per sampled pixel).
CACHE_SIZES = 4


@dataclass(frozen=True)
class _Sampling:
    """The sampled pixels whose rays can meet the bands, flat in the frame, with per pixel
    the depths (mm) that put its point in every band, its forward metres per metre of depth
    and whether it looks left; ``below`` is the offset of the pixel one row down."""

    index: np.ndarray
    lo_mm: np.ndarray
    hi_mm: np.ndarray
    forward: np.ndarray
    left: np.ndarray
    below: int


@lru_cache(maxsize=CACHE_SIZES)
def _sampling(
    shape: tuple[int, int], intr: Intrinsics, cfg: RowEndConfig, mount: CameraMount
) -> _Sampling:
    """The sampling of one frame size, config and mount (each band an interval of depth)."""
    rows_px, cols_px = shape
    frame = scaled(intr, cols_px, rows_px)
    step = cfg.downsample
    # The rows stop one short of the bottom: each sample is checked against the pixel below.
    row_ix = np.arange(step // 2, rows_px - 1, step)
    col_ix = np.arange(step // 2, cols_px, step)
    kx, ky = level_rays(frame, row_ix, col_ix, mount.roll_deg)
    pitch = math.radians(mount.pitch_deg)
    rise = math.sin(pitch) - ky * math.cos(pitch)
    forward = math.cos(pitch) + ky * math.sin(pitch)
    lo = np.zeros(ky.shape)
    hi = np.full(ky.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        # Forward band (the camera sits forward_m ahead of the base centre).
        ahead = forward > 0
        lo = np.where(ahead, np.maximum(lo, (cfg.min_range_m - mount.forward_m) / forward), lo)
        hi = np.where(ahead, np.minimum(hi, (cfg.max_range_m - mount.forward_m) / forward), -1.0)
        # Lateral band: |z kx| <= max_lateral_m.
        hi = np.minimum(hi, np.where(kx != 0, cfg.max_lateral_m / np.abs(kx), np.inf))
        # Height band: h + z rise within [min, max] (rise = 0: the camera's height decides).
        for target, is_min in ((cfg.min_height_m, True), (cfg.max_height_m, False)):
            z_at = (target - mount.height_m) / rise
            lower = rise > 0 if is_min else rise < 0  # the band starts at z_at
            lo = np.where(lower, np.maximum(lo, z_at), lo)
            hi = np.where((rise != 0) & ~lower, np.minimum(hi, z_at), hi)
            flat_ok = mount.height_m >= target if is_min else mount.height_m <= target
            if not flat_ok:
                hi = np.where(rise == 0, -1.0, hi)
    lo_mm = np.clip(np.ceil(lo * 1000.0), 1, 65535).astype(np.uint16)
    hi_mm = np.clip(np.floor(np.minimum(hi, 70.0) * 1000.0), 0, 65535).astype(np.uint16)
    # Rays that meet no band (most of those looking down at the ground) are never read.
    r, c = np.nonzero(lo_mm <= hi_mm)
    out = _Sampling(
        index=row_ix[r] * cols_px + col_ix[c],
        lo_mm=lo_mm[r, c],
        hi_mm=hi_mm[r, c],
        forward=forward[r, c],
        left=kx[r, c] < 0,
        below=cols_px,
    )
    for a in (out.index, out.lo_mm, out.hi_mm, out.forward, out.left):
        a.setflags(write=False)
    return out


def measure_walls(
    depth_mm: np.ndarray, cfg: RowEndConfig, intrinsics: Intrinsics, mount: CameraMount
) -> WallSight:
    """Where the walls end ahead in one uint16 mm depth frame (see the module docstring)."""
    shape = (int(depth_mm.shape[0]), int(depth_mm.shape[1]))
    s = _sampling(shape, intrinsics, cfg, mount)
    flat = depth_mm.reshape(-1)
    z = flat[s.index]
    keep = np.flatnonzero((z >= s.lo_mm) & (z <= s.hi_mm))
    z_mm = z[keep].astype(np.int32)
    below = flat[s.index[keep] + s.below].astype(np.int32)
    # A surface reads about the same in the next pixel; a lone noisy reading does not.
    same = np.abs(z_mm - below) * 1000 <= z_mm * round(cfg.agree_fraction * 1000)
    keep, z_mm = keep[same], z_mm[same]
    if keep.size == 0:
        return NOT_SEEN
    ahead_m = z_mm * (s.forward[keep] * 1e-3) + mount.forward_m
    is_left = s.left[keep]
    nbins = max(1, math.ceil((cfg.max_range_m - cfg.min_range_m) / cfg.bin_m))
    bins = np.minimum(((ahead_m - cfg.min_range_m) / cfg.bin_m).astype(np.int64), nbins - 1)
    # Empty runs of this many steps or fewer are holes (a run of max_gap_m ends the wall).
    hole_bins = max(0, math.ceil(cfg.max_gap_m / cfg.bin_m - 1e-9) - 1)
    ends: list[float] = []
    for side in (is_left, ~is_left):
        last = _last_canopy_bin(bins[side], nbins, cfg.min_bin_points, hole_bins)
        if last is None:
            continue
        if nbins - 1 - last <= hole_bins:
            return CONTINUES  # this wall may go on just beyond the range: not an end
        far_m = cfg.min_range_m + (last + 1) * cfg.bin_m
        tail = ahead_m[side & (ahead_m < far_m) & (ahead_m >= far_m - 1.0)]
        ends.append(_nearest_rank(tail, cfg.end_percentile) if tail.size else far_m)
    return WallSight(max(ends), False) if ends else NOT_SEEN


def _nearest_rank(a: np.ndarray, q: float) -> float:
    """The nearest-rank ``q``-th percentile (one partition: np.percentile costs more than
    the rest of this module)."""
    k = min(a.size - 1, max(0, math.ceil(q / 100.0 * a.size) - 1))
    return float(np.partition(a, k)[k])


def _last_canopy_bin(bins: np.ndarray, nbins: int, min_points: int, hole_bins: int) -> int | None:
    """The last step of the canopy run that starts at the nearest step holding canopy."""
    full = np.flatnonzero(np.bincount(bins, minlength=nbins) >= min_points)
    if full.size == 0:
        return None
    breaks = np.flatnonzero(np.diff(full) - 1 > hole_bins)
    return int(full[breaks[0]] if breaks.size else full[-1])


class RowEndTracker:
    """The row-end state across frames: the estimate, hysteresis, one event per row."""

    def __init__(self, cfg: RowEndConfig) -> None:
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        """Armed, no rows counted (the same frames then give the same states)."""
        self._ending = False
        self._agree = 0
        self._rows = 0
        self._state = RowEnd(None, False, False, 0)
        self.last_sight: WallSight = NOT_SEEN

    @property
    def state(self) -> RowEnd:
        """The latest state without its event (for frames that are not measured)."""
        s = self._state
        return RowEnd(s.distance_m, s.ending, False, s.rows)

    def update(self, depth_mm: np.ndarray, intrinsics: Intrinsics, mount: CameraMount) -> RowEnd:
        """Measure one frame and advance the state."""
        return self.observe(measure_walls(depth_mm, self.cfg, intrinsics, mount))

    def observe(self, sight: WallSight) -> RowEnd:
        """Advance the state with one frame's view of the walls."""
        cfg = self.cfg
        self.last_sight = sight
        if not self._ending:
            near = sight.end_m is not None and sight.end_m <= cfg.trigger_m
            self._agree = self._agree + 1 if near else 0
        else:
            beyond = sight.continues or (sight.end_m is not None and sight.end_m > cfg.release_m)
            self._agree = self._agree + 1 if beyond else 0
        event = False
        if self._agree >= cfg.min_frames:
            self._agree = 0
            self._ending = not self._ending
            if self._ending:
                event = True
                self._rows += 1
        self._state = RowEnd(sight.end_m, self._ending, event, self._rows)
        return self._state
