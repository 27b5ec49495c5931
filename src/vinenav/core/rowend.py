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
A side whose nearest canopy lies beyond ``max_wall_start_m`` has no lane wall (past the row
end, the headland's far edge or the next block is not the lane running on).
A side whose canopy reaches within ``max_gap_m`` of ``max_range_m`` continues beyond what
the depth sees. The lane continues while either side does (turned towards one wall, the
robot sees that wall end where it leaves the view; the other one runs on); otherwise its
end is the farther of the two sides' ends, each the ``end_percentile`` of the forward
distances of its last metre of canopy (the depth noise spreads the last leaves forward and
back; the maximum would follow the noise).

Walls that end in view are evidence only when the view beyond them is open: an object in the
lane within ``occluder_range_m`` (at least ``min_bin_points`` points within
``occluder_half_width_m`` of the centre line; a person the robot stopped for) hides the walls
behind it, so the frame is ``hidden`` and says nothing. So is a frame washed out by sunlight:
:class:`RowEndTracker` keeps the median share of sampled pixels that read over the last
``washout_history`` trusted frames, and a frame that reads ``washout_drop`` less than that has
lost its depth (the far walls first: they would seem to end early).

:class:`RowEndTracker` turns the per-frame estimate into a state with hysteresis: the row end
is declared (``event``, once) when the walls end within ``trigger_m`` on ``min_frames``
frames in a row, and re-armed only when they are seen continuing beyond ``release_m`` on as
many frames: the next row. A hidden or washed-out frame neither adds to nor breaks a run.

:class:`RunOut` is the single-row planner's behaviour past the event: where the depth window
is lost (the open headland ahead), it drives straight on, at ``run_out_speed_m_s``, the
estimated distance that remains (the latest estimate, less the distance commanded since), then
stops with the reason :data:`ROW_END_STOP` until the walls are seen continuing again.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from vinenav.core.camera import CameraMount, Intrinsics, level_rays, scaled
from vinenav.core.last_sampling import LastSampling
from vinenav.core.settings import RowEndConfig
from vinenav.core.types import Command, RowEnd, Source

#: Why a frame says nothing about the walls (``WallSight.hidden``).
OCCLUDED = "an object in the lane hides the walls"
WASHED_OUT = "depth washed out"
#: The reason of the single-row planner's stop at the row end (:class:`RunOut`); the
#: simulator scores a stop with it near the canopy end as the row reached.
ROW_END_STOP = "row end"


@dataclass(frozen=True)
class WallSight:
    """One frame's view of the walls: where they end, or whether they continue."""

    #: Distance ahead of the base footprint centre to the walls' end (None: not ended).
    end_m: float | None
    #: The walls reach the far end of the range: they continue beyond what the depth sees.
    continues: bool
    #: Why this frame is no evidence either way ("" when it is).
    hidden: str = ""
    #: Share of the sampled pixels with a reading (the tracker's washout test).
    valid_share: float = field(default=1.0, compare=False)

    @property
    def seen(self) -> bool:
        return self.continues or self.end_m is not None


NOT_SEEN = WallSight(None, False)
CONTINUES = WallSight(None, True)

#: Per-size samplings kept (~30 bytes per sampled pixel).
CACHE_SIZES = 4
#: A share that stays low this many frames in a row is the scene (open field), not a burst of
#: sunlight (8 frames long on average in the simulator): the baseline starts again from it.
RESTART_FRAMES = 60


@dataclass(frozen=True)
class _Sampling:
    """The sampled pixels whose rays can meet the bands, flat in the frame (``index``) and
    the pixel one row down of each (``index_below``), with per pixel the depths (mm) that put
    its point in every band, as the lowest one and their number (``lo_mm``, ``count_mm``), its
    forward and rightward metres per mm of depth and its bin offset (``nbins`` for the left
    side, 0 for the right)."""

    index: np.ndarray
    index_below: np.ndarray
    lo_mm: np.ndarray
    count_mm: np.ndarray
    forward: np.ndarray
    right: np.ndarray
    side: np.ndarray
    nbins: int


@lru_cache(maxsize=CACHE_SIZES)
def _make_sampling(
    shape: tuple[int, int], intr: Intrinsics, cfg: RowEndConfig, mount: CameraMount
) -> _Sampling:
    """The sampling of one frame size, config and mount (each band an interval of depth)."""
    rows_px, cols_px = shape
    frame = scaled(intr, cols_px, rows_px)
    step = cfg.downsample
    # Rows are sampled sparser than columns: along a wall depth changes from column to
    # column (the bins need them), while rows only repeat a column's depth at other heights.
    row_step = step * cfg.row_step_factor
    # The rows stop one short of the bottom: each sample is checked against the pixel below.
    row_ix = np.arange(row_step // 2, rows_px - 1, row_step)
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
    lo_mm = np.clip(np.ceil(lo * 1000.0), 1, 65535).astype(np.int64)
    hi_mm = np.clip(np.floor(np.minimum(hi, 70.0) * 1000.0), 0, 65535).astype(np.int64)
    # Rays that meet no band (most of those looking down at the ground) are never read.
    r, c = np.nonzero(lo_mm <= hi_mm)
    nbins = max(1, math.ceil((cfg.max_range_m - cfg.min_range_m) / cfg.bin_m))
    index = (row_ix[r] * cols_px + col_ix[c]).astype(np.intp)
    out = _Sampling(
        index=index,
        index_below=index + cols_px,
        lo_mm=lo_mm[r, c].astype(np.uint16),
        # lo <= z <= hi as (z - lo) mod 2^16 < hi - lo + 1: lo >= 1, so the count fits.
        count_mm=(hi_mm[r, c] - lo_mm[r, c] + 1).astype(np.uint16),
        forward=forward[r, c] * 1e-3,
        right=kx[r, c] * 1e-3,
        side=np.where(kx[r, c] < 0, nbins, 0).astype(np.int64),
        nbins=nbins,
    )
    for a in (out.index, out.index_below, out.lo_mm, out.count_mm, out.forward, out.right):
        a.setflags(write=False)
    out.side.setflags(write=False)
    return out


#: The last call's sampling (see :mod:`vinenav.core.last_sampling`).
_LAST: LastSampling[RowEndConfig, _Sampling] = LastSampling(_make_sampling)


def measure_walls(
    depth_mm: np.ndarray, cfg: RowEndConfig, intrinsics: Intrinsics, mount: CameraMount
) -> WallSight:
    """Where the walls end ahead in one uint16 mm depth frame (see the module docstring)."""
    shape = (int(depth_mm.shape[0]), int(depth_mm.shape[1]))
    s = _LAST.get(shape, intrinsics, cfg, mount)
    flat = depth_mm.reshape(-1)
    z = flat[s.index]
    share = float(np.count_nonzero(z)) / max(1, z.size)
    # A surface reads about the same in the next pixel; a lone noisy reading does not. Tested
    # on every sample at once: cheaper than picking the band's samples out first.
    z32 = z.astype(np.int32)
    same = np.abs(z32 - flat[s.index_below]) * 1000 <= z32 * round(cfg.agree_fraction * 1000)
    # In the bands (lo <= z <= hi in one comparison: below lo wraps round) and agreeing.
    keep = np.flatnonzero(((z - s.lo_mm) < s.count_mm) & same)
    if keep.size == 0:
        return WallSight(None, False, valid_share=share)
    z_mm = z32[keep]
    ahead_m = z_mm * s.forward[keep] + mount.forward_m
    nbins = s.nbins
    # Each point's step, the left side's numbered after the right's: one count for both.
    code = np.minimum(((ahead_m - cfg.min_range_m) / cfg.bin_m).astype(np.int64), nbins - 1)
    code += s.side[keep]
    counts = np.bincount(code, minlength=2 * nbins).tolist()
    # Empty runs of this many steps or fewer are holes (a run of max_gap_m ends the wall).
    hole_bins = max(0, math.ceil(cfg.max_gap_m / cfg.bin_m - 1e-9) - 1)
    start_bins = math.ceil((cfg.max_wall_start_m - cfg.min_range_m) / cfg.bin_m - 1e-9)
    lasts: list[tuple[int, int]] = []
    for base in (nbins, 0):  # left, right
        side = counts[base : base + nbins]
        last = _last_canopy_bin(side, cfg.min_bin_points, hole_bins, start_bins)
        if last is None:
            continue
        if nbins - 1 - last <= hole_bins:
            return WallSight(None, True, valid_share=share)  # may go on beyond the range
        lasts.append((base, last))
    if cfg.occluder_range_m > 0 and _occluded(z_mm, ahead_m, s.right[keep], cfg):
        return WallSight(None, False, OCCLUDED, share)
    if not lasts:
        return WallSight(None, False, valid_share=share)
    ends = []
    for base, last in lasts:
        far_m = cfg.min_range_m + (last + 1) * cfg.bin_m
        first = base + max(0, last + 1 - math.ceil(1.0 / cfg.bin_m - 1e-9))
        tail = ahead_m[(code >= first) & (code <= base + last)]
        tail = tail[tail >= far_m - 1.0]
        ends.append(_nearest_rank(tail, cfg.end_percentile) if tail.size else far_m)
    return WallSight(max(ends), False, valid_share=share)


def _occluded(z_mm: np.ndarray, ahead_m: np.ndarray, right: np.ndarray, cfg: RowEndConfig) -> bool:
    """Something stands in the lane near enough to hide the walls behind it."""
    near = ahead_m <= cfg.occluder_range_m
    if np.count_nonzero(near) < cfg.min_bin_points:
        return False
    inside = np.abs(z_mm[near] * right[near]) <= cfg.occluder_half_width_m
    return int(np.count_nonzero(inside)) >= cfg.min_bin_points


def _nearest_rank(a: np.ndarray, q: float) -> float:
    """The nearest-rank ``q``-th percentile (one partition: np.percentile costs more than
    the rest of this module)."""
    k = min(a.size - 1, max(0, math.ceil(q / 100.0 * a.size) - 1))
    return float(np.partition(a, k)[k])


def _last_canopy_bin(
    counts: list[int], min_points: int, hole_bins: int, start_bins: int
) -> int | None:
    """The last step of the canopy run that starts at the nearest step holding canopy, if
    that is within ``start_bins`` steps (canopy seen only farther off is not a lane wall)."""
    last = None
    for i, n in enumerate(counts):
        if n < min_points:
            continue
        if last is None and i >= start_bins:
            return None
        if last is not None and i - last - 1 > hole_bins:
            break
        last = i
    return last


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
        self._shares: deque[float] = deque(maxlen=self.cfg.washout_history)
        self._low = 0
        self.last_sight: WallSight = NOT_SEEN
        #: Frames since the reset that said nothing (hidden or washed out).
        self.hidden_frames = 0

    @property
    def state(self) -> RowEnd:
        """The latest state without its event (for frames that are not measured)."""
        s = self._state
        return RowEnd(s.distance_m, s.ending, False, s.rows)

    def update(self, depth_mm: np.ndarray, intrinsics: Intrinsics, mount: CameraMount) -> RowEnd:
        """Measure one frame and advance the state."""
        return self.observe(measure_walls(depth_mm, self.cfg, intrinsics, mount))

    def washed_out(self, share: float) -> bool:
        """``share`` (of sampled pixels that read) is ``washout_drop`` below the median of
        the last trusted frames; a trusted share joins them."""
        cfg = self.cfg
        shares = self._shares
        judged = cfg.washout_drop < 1.0 and len(shares) >= min(3, cfg.washout_history)
        if judged and share < sorted(shares)[len(shares) // 2] - cfg.washout_drop:
            self._low += 1
            if self._low < RESTART_FRAMES:
                return True
            shares.clear()  # low for long: the scene changed, not the sunlight
        self._low = 0
        shares.append(share)
        return False

    def observe(self, sight: WallSight) -> RowEnd:
        """Advance the state with one frame's view of the walls."""
        cfg = self.cfg
        if not sight.hidden and self.washed_out(sight.valid_share):
            sight = replace(sight, end_m=None, continues=False, hidden=WASHED_OUT)
        self.last_sight = sight
        if sight.hidden:
            # No evidence either way: the run of agreeing frames is held, not broken.
            self.hidden_frames += 1
            self._state = RowEnd(None, self._ending, False, self._rows)
            return self._state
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


class RunOut:
    """The single-row planner past the row-end event (see the module docstring).

    Per frame, :meth:`apply` takes the planner's decision and the row-end state of the frame
    before, and :meth:`sent` the command that went out (its speed is what moved the robot
    since). ``enabled`` False (the block follower, which drives the headland on odometry
    itself): commands pass unchanged."""

    def __init__(self, cfg: RowEndConfig) -> None:
        self.cfg = cfg
        self.enabled = cfg.run_out
        self.reset()

    def reset(self) -> None:
        self._left_m: float | None = None
        self._stamp: float | None = None
        self._linear = 0.0
        self._done = False

    @property
    def left_m(self) -> float | None:
        """The distance still to drive to the row end (None: no row end declared)."""
        return self._left_m

    def sent(self, linear_m_s: float, stamp_s: float) -> None:
        self._linear, self._stamp = linear_m_s, stamp_s

    def apply(self, cmd: Command, state: RowEnd, stamp_s: float) -> Command:
        """``cmd``, or the run-out's straight drive, or its stop at the row end."""
        moved = 0.0
        if self._stamp is not None:
            moved = max(0.0, self._linear) * max(0.0, stamp_s - self._stamp)
        if not (self.enabled and state.ending):
            self._left_m, self._done = None, False
            return cmd
        if state.distance_m is not None:
            # The newest estimate, of the frame before: the robot has moved on since.
            self._left_m = state.distance_m - moved
        elif self._left_m is not None:
            self._left_m -= moved
        if self._left_m is None or cmd.source is Source.OBSTACLE:
            return cmd
        if self._left_m <= 0.0:
            self._done = True
        if self._done:
            return Command.stop(f"{ROW_END_STOP}: the walls ended here (stopped after the run-out)")
        if not (cmd.is_stop and cmd.source is Source.STOP):
            return cmd
        speed = self.cfg.run_out_speed_m_s
        return Command(
            speed,
            0.0,
            Source.ODOMETRY,
            f"{ROW_END_STOP} {self._left_m:.1f} m ahead: straight on at {speed:.2f} m/s "
            f"({cmd.reason})",
        )
