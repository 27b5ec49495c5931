"""Obstacle stop: enough near depth pixels inside the robot's corridor, above the ground.

The check is metric. Each valid depth pixel (u, v, z) is back-projected with the camera
intrinsics (those of the colour stream when depth is aligned to colour, as the planner's
``camera.aligned`` says, else those of the depth stream; scaled when the frame size differs
from the configured one): lateral x = (u - cx) z / fx, vertical y = (v - cy) z / fy (down
positive). A pixel is an obstacle pixel when

- 0 < z < ``near_mm`` (0 = invalid: unknown, not near),
- |x| < ``corridor_half_width_m`` (the footprint's half width plus a margin), and
- its height above the ground, h + z sin(pitch) - y cos(pitch), is more than
  ``ground_clearance_m`` (pitch > 0 looks up), so the ground in the bottom rows of an open
  lane never counts. h, pitch and roll are the camera's mount (``camera.mount``); with a
  roll the ray (x, y) is first rotated about the optical axis back to level
  (:func:`vinenav.core.camera.level_rays`).

The robot stops when there are more such pixels than ``min_pixels``, which is given for a
640 x 480 frame and scaled by the frame's area (at least one pixel is always needed).
``roi_x`` / ``roi_y`` remain an outer bound in image fractions (default: the whole frame).
The pixels are counted on every ``downsample``-th row and column (the detector's grid at 4)
and the count scaled by ``downsample``^2: a w x h obstacle holds at least floor(w / n)
floor(h / n) samples, so the smallest square that always stops is 24 x 24 pixels at n = 4
(5 cm at 0.8 m), against 21 x 21 counting every pixel. Like ``min_pixels``, ``downsample`` is
given for a 640 x 480 frame: a smaller frame is sampled finer (:func:`sample_step`), so a stop
takes as many samples at any size.

Two things the plain rule misses:

- the bottom edge of the view (the lowest ``EDGE_ROWS_FRACTION`` of the rows): a solid seen
  there goes on below the view, towards the robot, so there a pixel counts up to
  ``EDGE_REACH`` x ``near_mm``. A camera 1.2 m up sees a 0.6 m box whose near face is 0.6 m
  ahead only on its top, 0.9 m and more away.
- a ground plane that is no ground: when more than ``min_pixels`` of the corridor (within
  3 m) lie over 0.25 m below the mount's ground plane, the mount estimate took a level
  surface above the ground for it (a box's top filling a tall camera's lower image), and
  the check is done again with the ground at the median height of what lies below
  (:func:`lowered_mount`); the ground is the lowest surface seen.

Each condition bounds the depth of a fixed pixel from above, so per frame size (and
intrinsics, config and mount) one uint16 image of depth limits is computed and cached; a
frame then costs one pass of OpenCV's ``inRange`` over the samples (1 <= z <= limit - 1 per
pixel), a count, and one more pass for the ground test when it does not stop.
"""

from __future__ import annotations

import logging
import math
from dataclasses import replace
from functools import lru_cache

import cv2
import numpy as np

from vinenav.core.camera import (
    CameraConfig,
    CameraMount,
    Intrinsics,
    frame_intrinsics,
    level_rays,
    scaled,
)
from vinenav.core.settings import ObstacleConfig

log = logging.getLogger(__name__)

#: ``min_pixels`` is given for a frame of this many pixels and scaled by area.
REFERENCE_PIXELS = 640 * 480


def roi_bounds(shape: tuple[int, int], cfg: ObstacleConfig) -> tuple[int, int, int, int]:
    """(row0, row1, col0, col1) of the outer image bound in a frame of ``shape`` (never empty)."""
    height, width = shape
    r0, r1 = (int(round(f * height)) for f in cfg.roi_y)
    c0, c1 = (int(round(f * width)) for f in cfg.roi_x)
    r0, c0 = min(max(r0, 0), height - 1), min(max(c0, 0), width - 1)
    return r0, max(r1, r0 + 1), c0, max(c1, c0 + 1)


def min_pixels_for(shape: tuple[int, int], cfg: ObstacleConfig) -> int:
    """``min_pixels`` (given at 640 x 480) scaled to a frame of ``shape``."""
    return int(math.floor(cfg.min_pixels * shape[0] * shape[1] / REFERENCE_PIXELS))


#: The view's bottom edge: the lowest rows, this share of the image height. A solid seen there
#: goes on below the view, towards the robot, so its near face may be nearer than it reads:
#: a camera 1.2 m up sees a 0.6 m box 0.6 m ahead only on its top, at 0.9-1.2 m.
EDGE_ROWS_FRACTION = 0.04
#: At the bottom edge a pixel counts up to this many times ``near_mm`` (within the corridor
#: and over the clearance, as everywhere): the part of an obstacle hidden under the view is
#: taken to be no deeper than a quarter of the stop distance. On the geometry benchmark's
#: development seeds (101, 102) 1.25 stops every box and person within 0.8 m, and 2.0 also
#: stopped for canopy 1.0-1.6 m ahead in a yawed robot's path.
EDGE_REACH = 1.25

#: A surface seen this far below the mount's ground plane, in the corridor and nearer than
#: BELOW_RANGE_MM, means the "ground" is no ground: the mount estimate locked onto a level
#: surface above it (a box's top fills the lower image of a tall camera). A downhill grade
#: of 10 % from 2 m ahead drops 0.1 m by 3 m.
BELOW_GROUND_M = 0.25
BELOW_RANGE_MM = 3000
#: The lowered ground's height is rounded to this (m), so a few mounts are cached, not one
#: per frame.
LOWERED_STEP_M = 0.02

#: The below-ground bounds on the window of samples where they are not empty: (row0, row1,
#: col0, col1) in the sampled grid, and lo, hi and drop there.
_Below = tuple[tuple[int, int, int, int], np.ndarray, np.ndarray, np.ndarray]
_Bounds = tuple[np.ndarray, np.ndarray, tuple[int, int, int, int], _Below]

#: Per-size depth limits kept: a robot sees one frame size; at the largest frame the
#: planner takes (``planner.max_frame_pixels``, 2 bytes a pixel) this is at most ~100 MB.
CACHE_SIZES = 4


def sample_step(shape: tuple[int, int], cfg: ObstacleConfig) -> int:
    """The grid step on a frame of ``shape``: ``downsample`` scaled by the frame's side
    against 640 x 480 (never above ``downsample``, at least 1): 4 at 640 x 480, 2 at
    320 x 240, 1 at 160 x 120. At a fixed step 4 a 160 x 120 frame's threshold (25 pixels)
    was two samples of 16: a few stray near pixels stopped the robot on about one frame in nine
    of a simulated 2-row block without obstacles (full_canopy, seed 3, image_scale 0.25)."""
    scale = math.sqrt(shape[0] * shape[1] / REFERENCE_PIXELS)
    return max(1, min(cfg.downsample, int(round(cfg.downsample * scale))))


def sample_offset(step: int) -> int:
    """The first sampled row and column of each ``step`` x ``step`` block (near its centre)."""
    return (step - 1) // 2


def edge_rows(height: int) -> int:
    """How many bottom image rows form the view's bottom edge (at least one)."""
    return max(1, int(round(EDGE_ROWS_FRACTION * height)))


@lru_cache(maxsize=CACHE_SIZES)
def depth_limits_mm(
    shape: tuple[int, int],
    intr: Intrinsics,
    cfg: ObstacleConfig,
    mount: CameraMount,
    step: int = 1,
) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """Per sampled pixel of the outer bound (every ``step``-th row and column from
    :func:`sample_offset`), the depth (mm) below which it is an obstacle pixel.

    Every condition is "z below something" for a fixed pixel: |x| = |u - cx| / fx z < W gives
    z < W fx / |u - cx| per column; the height above the ground h + z sin p - y cos p > c with
    y = (v - cy) / fy z gives z ((v - cy) / fy cos p - sin p) < h - c, a bound per row where the
    bracket is positive (rays pointing below the clearance plane); and z < ``near_mm``, or
    ``EDGE_REACH`` x ``near_mm`` in the bottom edge rows (:func:`edge_rows`). With z an integer
    number of millimetres, z < t is z < ceil(t). With a roll, x and y are those of the unrolled
    ray, so both bounds vary per pixel. Computed once per frame size, intrinsics, config,
    mount and step.
    """
    frame = scaled(intr, shape[1], shape[0])
    bounds = roi_bounds(shape, cfg)
    r0, r1, c0, c1 = bounds
    o = sample_offset(step)
    rows, cols = np.arange(r0 + o, r1, step), np.arange(c0 + o, c1, step)
    if rows.size == 0 or cols.size == 0:  # a bound thinner than the step: its first pixel
        rows, cols = np.arange(r0, r0 + 1), np.arange(c0, c0 + 1)
    right, down = level_rays(frame, rows, cols, mount.roll_deg)
    big = 65536.0
    with np.errstate(divide="ignore"):
        col = np.abs(right)
        col_mm = np.where(col > 0, 1000.0 * cfg.corridor_half_width_m / col, big)
        pitch = math.radians(mount.pitch_deg)
        ray = down * math.cos(pitch) - math.sin(pitch)
        room = mount.height_m - cfg.ground_clearance_m
        if room > 0:
            row_mm = np.where(ray > 0, 1000.0 * room / ray, big)
        else:  # the camera is below the clearance plane: only rays pointing above it count
            row_mm = np.where(ray < 0, 1000.0 * room / ray, 0.0)
    edge = rows >= shape[0] - edge_rows(shape[0])
    near = np.where(edge, EDGE_REACH * cfg.near_mm, float(cfg.near_mm))[:, None]
    limit = np.minimum(np.minimum(col_mm, row_mm), near)
    limit = np.clip(np.ceil(limit), 0, 65535).astype(np.uint16)
    limit.setflags(write=False)
    return limit, bounds


@lru_cache(maxsize=CACHE_SIZES)
def _range_bounds(
    shape: tuple[int, int], intr: Intrinsics, cfg: ObstacleConfig, mount: CameraMount, step: int
) -> _Bounds:
    """``inRange``'s per-pixel bounds of the obstacle depths: 1 (0 is invalid: unknown, not
    near) to limit - 1 (z < limit; a limit of 0 or 1 gives the empty range [1, 0]); the outer
    bound; and :func:`below_ground_bounds`."""
    limit, bounds = depth_limits_mm(shape, intr, cfg, mount, step)
    upper = np.maximum(limit, 1) - np.uint16(1)
    lower = np.ones_like(limit)
    for a in (lower, upper):
        a.setflags(write=False)
    return lower, upper, bounds, _below_window(shape, intr, cfg, mount, step)


@lru_cache(maxsize=CACHE_SIZES)
def _below_window(
    shape: tuple[int, int], intr: Intrinsics, cfg: ObstacleConfig, mount: CameraMount, step: int
) -> _Below:
    """:func:`below_ground_bounds` cut to the smallest window of samples that holds every
    non-empty range (rays into the ground nearby, in the corridor: a few percent of the
    frame), so :func:`_lowered` reads only that (empty ranges count nothing anyway)."""
    lo, hi, drop = below_ground_bounds(shape, intr, cfg, mount, step)
    some = lo <= hi
    rows, cols = np.flatnonzero(some.any(axis=1)), np.flatnonzero(some.any(axis=0))
    if rows.size == 0:
        window = (0, 0, 0, 0)
    else:
        window = (int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1)
    r0, r1, c0, c1 = window
    out = tuple(np.ascontiguousarray(a[r0:r1, c0:c1]) for a in (lo, hi, drop))
    for a in out:
        a.setflags(write=False)
    return window, out[0], out[1], out[2]


@lru_cache(maxsize=CACHE_SIZES)
def below_ground_bounds(
    shape: tuple[int, int], intr: Intrinsics, cfg: ObstacleConfig, mount: CameraMount, step: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``inRange``'s bounds of the depths (mm) that put a sampled pixel's point more than
    :data:`BELOW_GROUND_M` below the mount's ground plane, inside the corridor and nearer than
    :data:`BELOW_RANGE_MM`, and per sample the drop below the camera per mm of depth.

    A point at depth z lies z ray below the camera, ray = (v - cy) / fy cos p - sin p per
    metre of depth (of the unrolled ray, as in :func:`depth_limits_mm`), so it lies more than
    b below the plane h under the camera where z ray > h + b: z > (h + b) / ray, for rays
    pointing down (ray > 0); the corridor and the range bound z from above."""
    frame = scaled(intr, shape[1], shape[0])
    r0, r1, c0, c1 = roi_bounds(shape, cfg)
    o = sample_offset(step)
    rows, cols = np.arange(r0 + o, r1, step), np.arange(c0 + o, c1, step)
    if rows.size == 0 or cols.size == 0:
        rows, cols = np.arange(r0, r0 + 1), np.arange(c0, c0 + 1)
    right, down = level_rays(frame, rows, cols, mount.roll_deg)
    pitch = math.radians(mount.pitch_deg)
    ray = down * math.cos(pitch) - math.sin(pitch)
    with np.errstate(divide="ignore", invalid="ignore"):
        lower = np.where(ray > 0, 1000.0 * (mount.height_m + BELOW_GROUND_M) / ray, 65535.0)
        side = np.where(
            np.abs(right) > 0, 1000.0 * cfg.corridor_half_width_m / np.abs(right), 65535.0
        )
    upper = np.minimum(side, BELOW_RANGE_MM - 1)
    lo = np.clip(np.floor(lower) + 1, 1, 65535).astype(np.uint16)  # z > t: z >= floor(t) + 1
    hi = np.clip(np.ceil(upper) - 1, 0, 65535).astype(np.uint16)  # z < t: z <= ceil(t) - 1
    drop = (ray / 1000.0).astype(np.float64)
    for a in (lo, hi, drop):
        a.setflags(write=False)
    return lo, hi, drop


def lowered_mount(
    depth_mm: np.ndarray, cfg: ObstacleConfig, intr: Intrinsics, mount: CameraMount
) -> CameraMount | None:
    """The mount with the ground moved down to the surface seen below its ground plane (more
    than ``min_pixels`` of the corridor, sampled, within :data:`BELOW_RANGE_MM`): the median
    drop of those points below the camera. None when the plane has no such surface under it.

    The ground is the lowest surface seen (nothing solid lies below it); a ground estimate
    that a box's top took over leaves the real ground visible behind and beside the box, more
    than :data:`BELOW_GROUND_M` below its plane, and with that mount the box would be
    ground. The height is rounded to :data:`LOWERED_STEP_M` and never below the mount's."""
    shape = (int(depth_mm.shape[0]), int(depth_mm.shape[1]))
    step = sample_step(shape, cfg)
    lo, _, _ = below_ground_bounds(shape, intr, cfg, mount, step)
    roi = _sampled(depth_mm, roi_bounds(shape, cfg), step, lo.shape)
    below = _below_window(shape, intr, cfg, mount, step)
    return _lowered(roi, below, min_pixels_for(shape, cfg), step, mount)


def _lowered(
    roi: np.ndarray,
    below: _Below,
    threshold: int,
    step: int,
    mount: CameraMount,
) -> CameraMount | None:
    (r0, r1, c0, c1), lo, hi, drop = below
    if r1 == r0:
        return None  # no sample's ray meets the ground below the plane nearby
    roi = roi[r0:r1, c0:c1]
    mask = cv2.inRange(roi, lo, hi)
    if cv2.countNonZero(mask) * step * step <= threshold:
        return None
    hit = mask != 0
    height = float(np.median(roi[hit] * drop[hit]))
    height = round(height / LOWERED_STEP_M) * LOWERED_STEP_M
    return replace(mount, height_m=min(max(height, mount.height_m), 5.0))


def _sampled(
    depth_mm: np.ndarray, bounds: tuple[int, int, int, int], step: int, shape: tuple[int, ...]
) -> np.ndarray:
    """The sampled pixels of the outer bound (C-contiguous rows, as OpenCV reads them)."""
    r0, r1, c0, c1 = bounds
    o = sample_offset(step)
    roi = depth_mm[r0 + o : r1 : step, c0 + o : c1 : step]
    if roi.shape != shape:  # a bound thinner than the step (see depth_limits_mm)
        roi = depth_mm[r0 : r0 + 1, c0 : c0 + 1]
    if roi.strides[1] != roi.itemsize:
        roi = np.ascontiguousarray(roi)
    return roi


class _LastBounds:
    """The bounds of the last call, found by identity: the planner passes the same config,
    intrinsics and mount objects frame after frame, and hashing three dataclasses per frame
    costs more than the check's arithmetic."""

    key: tuple[object, ...] = ()
    value: _Bounds | None = None


_LAST = _LastBounds()


def _bounds_for(
    shape: tuple[int, int], intr: Intrinsics, cfg: ObstacleConfig, mount: CameraMount, step: int
) -> _Bounds:
    last = _LAST.key
    if (
        _LAST.value is not None
        and last[0] == shape
        and last[1] is intr
        and last[2] is cfg
        and last[3] is mount
        and last[4] == step
    ):
        return _LAST.value
    value = _range_bounds(shape, intr, cfg, mount, step)
    _LAST.key, _LAST.value = (shape, intr, cfg, mount, step), value
    return value


def _resolved(
    intrinsics: Intrinsics | None, mount: CameraMount | None
) -> tuple[Intrinsics, CameraMount]:
    if intrinsics is None or mount is None:
        default = CameraConfig()
        intrinsics = frame_intrinsics(default) if intrinsics is None else intrinsics
        mount = default.mount if mount is None else mount
    return intrinsics, mount


def _in_range(
    depth_mm: np.ndarray,
    cfg: ObstacleConfig,
    intrinsics: Intrinsics | None,
    mount: CameraMount | None,
    step: int,
) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """255 where a sampled pixel of the outer bound is an obstacle pixel, else 0; the bound."""
    intrinsics, mount = _resolved(intrinsics, mount)
    shape = (int(depth_mm.shape[0]), int(depth_mm.shape[1]))
    lower, upper, bounds, _ = _bounds_for(shape, intrinsics, cfg, mount, step)
    return cv2.inRange(_sampled(depth_mm, bounds, step, lower.shape), lower, upper), bounds


def obstacle_mask(
    depth_mm: np.ndarray,
    cfg: ObstacleConfig,
    intrinsics: Intrinsics | None = None,
    mount: CameraMount | None = None,
) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """Boolean mask of obstacle pixels inside the outer bound (every pixel, for pictures and
    tests; :func:`check_obstacle` samples every ``downsample``-th), and the bound."""
    mask, bounds = _in_range(depth_mm, cfg, intrinsics, mount, 1)
    return mask != 0, bounds


def check_obstacle(
    depth_mm: np.ndarray,
    cfg: ObstacleConfig,
    intrinsics: Intrinsics | None = None,
    mount: CameraMount | None = None,
    estimated: bool = True,
) -> tuple[bool, int]:
    """(stop?, number of obstacle pixels) for a uint16 mm frame.

    The pixels are counted on every n-th row and column (n = :func:`sample_step`:
    ``cfg.downsample`` at 640 x 480, finer on smaller frames) and the count is scaled by
    n^2 (a compact obstacle of w x h pixels holds at least floor(w / n) floor(h / n)
    samples), so a frame costs one pass over 1 / n^2 of it. ``intrinsics`` are those of
    the frame (see
    :func:`vinenav.core.camera.frame_intrinsics`); None means the default camera's aligned
    (colour) intrinsics; ``mount`` None the default mount. ``estimated``: the mount comes
    from the ground estimate, so a ground seen under its plane means it took a level surface
    for the ground (:func:`lowered_mount`); a configured mount (False) is taken as it is (its
    pitch may be off, and then the far ground lies under its plane too).
    """
    if not cfg.enabled:
        return False, 0
    shape = (int(depth_mm.shape[0]), int(depth_mm.shape[1]))
    step = sample_step(shape, cfg)
    threshold = min_pixels_for(shape, cfg)
    given = intrinsics is not None and mount is not None
    intrinsics, mount = _resolved(intrinsics, mount)
    lower, upper, bounds, below = _bounds_for(shape, intrinsics, cfg, mount, step)
    roi = _sampled(depth_mm, bounds, step, lower.shape)
    count = cv2.countNonZero(cv2.inRange(roi, lower, upper)) * step * step
    if count > threshold or not given or not estimated:
        return count > threshold, count
    lowered = _lowered(roi, below, threshold, step, mount)
    if lowered is not None:
        log.debug("ground seen below the mount's plane: checking at %.2f m", lowered.height_m)
        low, up, _, _ = _range_bounds(shape, intrinsics, cfg, lowered, step)
        count = max(count, cv2.countNonZero(cv2.inRange(roi, low, up)) * step * step)
    return count > threshold, count
