"""The frames the planner takes: the one depth policy and the shape/dtype checks.

Every way into the planner (the Python API, the ROS nodes, bag and RealSense replay, the
simulator) turns its depth into the planner's depth with :func:`depth_mm`, so one physical
reading means the same thing everywhere (docs/CONTRACTS.md, "Depth frames"):

- the planner's depth is H x W uint16 millimetres, 0 = no reading;
- uint16 input is millimetres (or counts of ``unit_mm``), float input is metres;
- a reading is valid only if it is finite and, rounded to whole millimetres, in
  (0, ``max_depth_mm``]; beyond the range, NaN, +-inf, zero and negative readings all
  become 0 (a depth camera reports "no return" in all these ways).

The policy is idempotent: the planner's own depth passes through unchanged (uint16 within
the range is returned as is, without a copy), so a frame converted at the edge (by an
image codec) and again in :meth:`Planner.plan` gives what one conversion gives.
"""

from __future__ import annotations

import datetime
import decimal
import math
import numbers
from typing import Any

import numpy as np

from vinenav.errors import FrameError

#: dtypes a depth frame may have: uint16 millimetres, float metres.
DEPTH_DTYPES: tuple[type[np.generic], ...] = (np.uint16, np.float32, np.float64)
#: The largest reading a uint16 frame can hold.
UINT16_MAX_MM = 65535
#: The planner's frame limits: each side at least MIN_FRAME_SIDE_PX (a detector mask and an
#: obstacle corridor need a few pixels), at most MAX_FRAME_SIDE_PX, the longer side at most
#: MAX_ASPECT_RATIO times the shorter (16:9 is 1.8; 20000 x 2 is a broken stream, not a
#: camera). ``planner.max_frame_pixels`` bounds the area (default 4096 x 3072).
MIN_FRAME_SIDE_PX = 16
MAX_FRAME_SIDE_PX = 16384
MAX_ASPECT_RATIO = 4.0
DEFAULT_MAX_FRAME_PIXELS = 4096 * 3072


def check_depth(
    depth: object,
    *,
    dtypes: tuple[type[np.generic], ...] = DEPTH_DTYPES,
    min_size: int = 1,
) -> np.ndarray:
    """``depth`` as an H x W array (an H x W x 1 one is viewed as H x W), or a FrameError."""
    if not isinstance(depth, np.ndarray):
        raise FrameError(f"depth frame must be a numpy array, got {type(depth).__name__}")
    if type(depth) is not np.ndarray:  # a subclass (np.matrix) indexes differently
        depth = depth.view(np.ndarray)
    if depth.ndim == 3 and depth.shape[2] == 1:
        depth = depth[:, :, 0]
    if depth.ndim != 2:
        raise FrameError(f"depth frame must be H x W, got shape {depth.shape}")
    if depth.dtype not in dtypes:
        if dtypes == (np.uint16,):
            raise FrameError(f"depth frame must be uint16 millimetres, got {depth.dtype}")
        raise FrameError(
            f"depth frame must be uint16 millimetres or float metres, got {depth.dtype}"
        )
    if depth.shape[0] < min_size or depth.shape[1] < min_size:
        raise FrameError(f"depth frame is too small: {depth.shape[0]} x {depth.shape[1]}")
    return depth


def check_frame_size(shape: tuple[int, ...], max_pixels: int) -> None:
    """A FrameError unless an H x W frame is within the planner's frame limits (above):
    checked on the shape alone, before any pixel is read, so a huge frame costs nothing."""
    height, width = int(shape[0]), int(shape[1])
    if min(height, width) < MIN_FRAME_SIDE_PX:
        raise FrameError(
            f"depth frame is too small: {height} x {width} (each side needs at least "
            f"{MIN_FRAME_SIDE_PX} px)"
        )
    if max(height, width) > MAX_FRAME_SIDE_PX:
        raise FrameError(
            f"depth frame is too large: {height} x {width} (each side at most "
            f"{MAX_FRAME_SIDE_PX} px)"
        )
    if height * width > max_pixels:
        raise FrameError(
            f"depth frame is too large: {height} x {width} = {height * width} pixels, above "
            f"planner.max_frame_pixels ({max_pixels})"
        )
    if max(height, width) > MAX_ASPECT_RATIO * min(height, width):
        raise FrameError(
            f"depth frame {height} x {width} is too narrow: the longer side is more than "
            f"{MAX_ASPECT_RATIO:g} times the shorter"
        )


def depth_mm(
    depth: object,
    max_depth_mm: int,
    *,
    unit_mm: float | None = None,
    min_size: int = 1,
) -> np.ndarray:
    """Any depth input as the planner's depth: H x W uint16 mm, 0 = no reading.

    ``unit_mm``: millimetres per count (e.g. a RealSense recording's depth units); None means
    1 for uint16 input and 1000 (metres) for float input. Raises :class:`FrameError` for a
    frame of the wrong type or shape, never for its readings.
    """
    if not 0 < max_depth_mm <= UINT16_MAX_MM:
        raise ValueError(f"max_depth_mm must be in (0, {UINT16_MAX_MM}], got {max_depth_mm}")
    arr = check_depth(depth, min_size=min_size)
    if arr.dtype == np.uint16 and unit_mm in (None, 1.0):
        # Already millimetres: only readings beyond the range change (the common case, none,
        # costs one max() and no copy).
        if arr.size == 0 or int(arr.max()) <= max_depth_mm:
            return arr
        return np.where(arr <= max_depth_mm, arr, np.uint16(0))
    scale = unit_mm if unit_mm is not None else (1.0 if arr.dtype == np.uint16 else 1000.0)
    # Float input stays in its own precision (float32 renders are rounded as float32, as the
    # simulator always did); uint16 counts are scaled in float64.
    work = arr if arr.dtype != np.uint16 else arr.astype(np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        mm = np.rint(work * scale)
        valid = (mm > 0) & (mm <= max_depth_mm)  # False for NaN; inf is beyond any range
    return np.where(valid, mm, 0).astype(np.uint16)


def check_rgb(rgb: object, shape: tuple[int, int] | None = None) -> np.ndarray:
    """``rgb`` if it is an H x W x 3 uint8 image (of ``shape`` (H, W) when given), or a
    FrameError."""
    if not isinstance(rgb, np.ndarray):
        raise FrameError(f"RGB frame must be a numpy array, got {type(rgb).__name__}")
    if rgb.dtype != np.uint8:
        raise FrameError(f"RGB frame must be uint8, got {rgb.dtype}")
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[0] < 1 or rgb.shape[1] < 1:
        raise FrameError(f"RGB frame must be H x W x 3, got shape {rgb.shape}")
    if shape is not None and rgb.shape[:2] != tuple(shape):
        raise FrameError(
            f"RGB frame ({rgb.shape[0]} x {rgb.shape[1]}) and depth frame "
            f"({shape[0]} x {shape[1]}) differ in size"
        )
    return rgb


def stamp_seconds(stamp: object) -> float:
    """A frame stamp in seconds, as a finite float, or a FrameError saying why not.

    Takes what the ways into the planner hand over: a real number (int, float, numpy scalar,
    ``Decimal``, a size-1 array), a numeric string (``"12.5"``), ``np.datetime64`` and
    ``datetime`` (seconds since the epoch), a ROS 2 ``builtin_interfaces/Time`` (``sec``,
    ``nanosec``), a ROS 1 ``rospy.Time`` (``secs``, ``nsecs``), an ``rclpy.time.Time``
    (``nanoseconds``) and a message header (its ``stamp``). NaN, +-inf, bools and anything
    else are refused: a stamp drives the shaping and the frozen-camera check, so a guess
    would be worse than a stop.
    """
    value = _stamp_value(stamp, depth=0)
    if not math.isfinite(value):
        raise FrameError(f"stamp {_short(stamp)} is not a finite time")
    return value


def _stamp_value(stamp: object, depth: int) -> float:
    bad = FrameError(f"stamp {_short(stamp)} is not a time in seconds")
    if isinstance(stamp, (bool, np.bool_)) or depth > 2:
        raise bad
    try:
        if isinstance(stamp, (numbers.Real, decimal.Decimal)):  # also numpy scalars, Fraction
            return float(stamp)
        if isinstance(stamp, str):
            return float(stamp.strip())
        if isinstance(stamp, np.datetime64):
            if np.isnat(stamp):
                raise bad
            # In the stamp's own unit (a conversion to ns would overflow beyond 2262).
            delta: Any = stamp - np.datetime64(0, "s")  # numpy's stubs say datetime.timedelta
            return float(delta / np.timedelta64(1, "s"))
        if isinstance(stamp, datetime.datetime):
            return stamp.timestamp()
        if isinstance(stamp, np.ndarray):
            if stamp.size != 1 or stamp.dtype.kind not in "iuf":
                raise bad
            return _stamp_value(stamp.reshape(-1)[0], depth + 1)
        for secs, nsecs in (("sec", "nanosec"), ("secs", "nsecs")):
            if hasattr(stamp, secs) and hasattr(stamp, nsecs):
                s, ns = getattr(stamp, secs), getattr(stamp, nsecs)
                if not all(isinstance(v, numbers.Integral) for v in (s, ns)):
                    raise bad
                return int(s) + int(ns) * 1e-9
        nanoseconds = getattr(stamp, "nanoseconds", None)
        if isinstance(nanoseconds, numbers.Integral):
            return int(nanoseconds) * 1e-9
        inner = getattr(stamp, "stamp", None)
        if inner is not None:
            return _stamp_value(inner, depth + 1)
    except FrameError:
        raise
    except Exception as exc:  # noqa: BLE001 - whatever a foreign object raises, it is no time
        raise bad from exc
    raise bad


def _short(value: object) -> str:
    """A value for a message, never a page long."""
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a broken __repr__ must not hide the real problem
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 60 else text[:57] + "..."
