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

Each condition bounds the depth of a fixed pixel from above, so per frame size (and
intrinsics, config and mount) one uint16 image of depth limits is computed and cached; a
frame then costs one pass of OpenCV's ``inRange`` (1 <= z <= limit - 1 per pixel) and a
count.
"""

from __future__ import annotations

import math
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


#: Per-size depth limits kept: a robot sees one frame size; at the largest frame the
#: planner takes (``planner.max_frame_pixels``, 2 bytes a pixel) this is at most ~100 MB.
CACHE_SIZES = 4


@lru_cache(maxsize=CACHE_SIZES)
def depth_limits_mm(
    shape: tuple[int, int], intr: Intrinsics, cfg: ObstacleConfig, mount: CameraMount
) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """Per pixel of the outer bound, the depth (mm) below which it is an obstacle pixel.

    Every condition is "z below something" for a fixed pixel: |x| = |u - cx| / fx z < W gives
    z < W fx / |u - cx| per column; the height above the ground h + z sin p - y cos p > c with
    y = (v - cy) / fy z gives z ((v - cy) / fy cos p - sin p) < h - c, a bound per row where the
    bracket is positive (rays pointing below the clearance plane). With z an integer number of
    millimetres, z < t is z < ceil(t). With a roll, x and y are those of the unrolled ray,
    so both bounds vary per pixel. Computed once per frame size, intrinsics, config and mount.
    """
    frame = scaled(intr, shape[1], shape[0])
    bounds = roi_bounds(shape, cfg)
    r0, r1, c0, c1 = bounds
    right, down = level_rays(frame, np.arange(r0, r1), np.arange(c0, c1), mount.roll_deg)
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
    limit = np.minimum(np.minimum(col_mm, row_mm), float(cfg.near_mm))
    limit = np.clip(np.ceil(limit), 0, 65535).astype(np.uint16)
    limit.setflags(write=False)
    return limit, bounds


@lru_cache(maxsize=CACHE_SIZES)
def _range_bounds(
    shape: tuple[int, int], intr: Intrinsics, cfg: ObstacleConfig, mount: CameraMount
) -> tuple[np.ndarray, np.ndarray, tuple[int, int, int, int]]:
    """``inRange``'s per-pixel bounds of the obstacle depths: 1 (0 is invalid: unknown, not
    near) to limit - 1 (z < limit; a limit of 0 or 1 gives the empty range [1, 0])."""
    limit, bounds = depth_limits_mm(shape, intr, cfg, mount)
    upper = np.maximum(limit, 1) - np.uint16(1)
    lower = np.ones_like(limit)
    for a in (lower, upper):
        a.setflags(write=False)
    return lower, upper, bounds


def _in_range(
    depth_mm: np.ndarray,
    cfg: ObstacleConfig,
    intrinsics: Intrinsics | None,
    mount: CameraMount | None,
) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """255 where a pixel of the outer bound is an obstacle pixel, else 0; and the bound."""
    if intrinsics is None or mount is None:
        default = CameraConfig()
        intrinsics = frame_intrinsics(default) if intrinsics is None else intrinsics
        mount = default.mount if mount is None else mount
    shape = (int(depth_mm.shape[0]), int(depth_mm.shape[1]))
    lower, upper, bounds = _range_bounds(shape, intrinsics, cfg, mount)
    r0, r1, c0, c1 = bounds
    roi = depth_mm[r0:r1, c0:c1]
    if roi.strides[1] != roi.itemsize:  # OpenCV reads rows of adjacent pixels
        roi = np.ascontiguousarray(roi)
    return cv2.inRange(roi, lower, upper), bounds


def obstacle_mask(
    depth_mm: np.ndarray,
    cfg: ObstacleConfig,
    intrinsics: Intrinsics | None = None,
    mount: CameraMount | None = None,
) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """Boolean mask of obstacle pixels inside the outer bound, and the bound."""
    mask, bounds = _in_range(depth_mm, cfg, intrinsics, mount)
    return mask != 0, bounds


def check_obstacle(
    depth_mm: np.ndarray,
    cfg: ObstacleConfig,
    intrinsics: Intrinsics | None = None,
    mount: CameraMount | None = None,
) -> tuple[bool, int]:
    """(stop?, number of obstacle pixels) for a uint16 mm frame.

    ``intrinsics`` are those of the frame (see :func:`vinenav.core.camera.frame_intrinsics`);
    None means the default camera's aligned (colour) intrinsics; ``mount`` None the default
    mount.
    """
    if not cfg.enabled:
        return False, 0
    mask, _ = _in_range(depth_mm, cfg, intrinsics, mount)
    count = cv2.countNonZero(mask)
    return count > min_pixels_for(depth_mm.shape[:2], cfg), count
