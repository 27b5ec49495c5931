"""sensor_msgs/Image <-> numpy and Command -> message values, without importing ROS.

ROS 1 and ROS 2 images have the same fields, so both nodes copy them into
:class:`ImageFields` and everything else here is plain numpy that tests run
without middleware. Every check raises :class:`MessageError` with a reason that
names the stream, so the node can log it and stop the robot.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vinenav.core.types import LABELS, Command
from vinenav.errors import ImageError

#: depth encoding -> (dtype, bytes per pixel)
DEPTH_ENCODINGS: dict[str, tuple[type[np.generic], int]] = {
    "16UC1": (np.uint16, 2),
    "mono16": (np.uint16, 2),
    "32FC1": (np.float32, 4),
}
#: colour encodings; bgr8 is reversed to the planner's RGB order.
COLOR_ENCODINGS: tuple[str, ...] = ("rgb8", "bgr8")


#: A message the planner cannot use; the text says which stream and why. The same class as
#: the bag reader's ImageError: both say "this image message cannot become a frame".
MessageError = ImageError


@dataclass(frozen=True)
class ImageFields:
    """The fields of a sensor_msgs/Image, middleware-free."""

    encoding: str
    height: int
    width: int
    step: int
    data: bytes | bytearray | memoryview | Any
    is_bigendian: bool = False
    stamp_s: float = 0.0
    frame_id: str = ""


def _raw(img: ImageFields, stream: str, bpp: int) -> np.ndarray:
    """The pixel bytes as a height x (width * bpp) uint8 view, after checking the layout."""
    if img.height <= 0 or img.width <= 0:
        raise MessageError(f"{stream} image: empty ({img.width}x{img.height})")
    row = img.width * bpp
    if img.step < row:
        raise MessageError(
            f"{stream} image: step {img.step} is less than width {img.width} x {bpp} bytes = {row}"
        )
    buf = np.frombuffer(img.data, dtype=np.uint8)
    expected = img.step * img.height
    if buf.size != expected:
        raise MessageError(
            f"{stream} image: {buf.size} bytes of data, expected step {img.step} x height "
            f"{img.height} = {expected}"
        )
    return buf.reshape(img.height, img.step)[:, :row]


def depth_to_mm(img: ImageFields, max_depth_mm: int = 65535) -> np.ndarray:
    """A depth image as uint16 millimetres (0 = no reading).

    32FC1 is taken as metres (the ROS convention); NaN, inf and values <= 0 become 0.
    """
    if img.encoding not in DEPTH_ENCODINGS:
        known = ", ".join(DEPTH_ENCODINGS)
        raise MessageError(f"depth image: encoding '{img.encoding}' is not supported ({known})")
    dtype, bpp = DEPTH_ENCODINGS[img.encoding]
    raw = np.ascontiguousarray(_raw(img, "depth", bpp))
    wire = np.dtype(dtype).newbyteorder(">" if img.is_bigendian else "<")
    values = raw.view(wire).reshape(img.height, img.width)
    if dtype is np.uint16:
        return values.astype(np.uint16)  # native order, and a copy the message no longer owns
    mm = values.astype(np.float64) * 1000.0
    mm[~np.isfinite(mm) | (mm <= 0.0)] = 0.0
    return np.clip(np.rint(mm), 0, max_depth_mm).astype(np.uint16)


def color_to_rgb(img: ImageFields) -> np.ndarray:
    """A colour image as H x W x 3 uint8 in RGB order."""
    if img.encoding not in COLOR_ENCODINGS:
        known = ", ".join(COLOR_ENCODINGS)
        raise MessageError(f"colour image: encoding '{img.encoding}' is not supported ({known})")
    raw = _raw(img, "colour", 3).reshape(img.height, img.width, 3)
    if img.encoding == "bgr8":
        raw = raw[..., ::-1]
    return np.ascontiguousarray(raw)


def rgb_to_fields(rgb: np.ndarray, stamp_s: float = 0.0, frame_id: str = "") -> ImageFields:
    """An RGB array as rgb8 image fields (for the debug image)."""
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected H x W x 3 uint8, got {rgb.dtype} {rgb.shape}")
    h, w = rgb.shape[:2]
    data = np.ascontiguousarray(rgb).tobytes()
    return ImageFields("rgb8", h, w, w * 3, data, False, stamp_s, frame_id)


def split_stamp(stamp_s: float) -> tuple[int, int]:
    """Seconds as (sec, nanosec) for a ROS header."""
    sec = math.floor(stamp_s)
    nsec = int(round((stamp_s - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return int(sec), nsec


def _finite(x: float | None) -> float | None:
    # JSON has no NaN; a missing value is clearer than a parse error downstream.
    return None if x is None or not math.isfinite(x) else float(x)


def state_dict(cmd: Command, stamp_s: float | None) -> dict[str, Any]:
    """What the state topic carries, as a JSON-ready dict."""
    probs = None
    if cmd.probabilities is not None:
        probs = {
            label: _finite(round(float(p), 4))
            for label, p in zip(LABELS, cmd.probabilities, strict=False)
        }
    return {
        "stamp": stamp_s,
        "source": cmd.source.value,
        "linear": _finite(cmd.linear_m_s),
        "angular": _finite(cmd.angular_rad_s),
        "d_px": _finite(cmd.d_px),
        "reason": cmd.reason,
        "probabilities": probs,
        "window": cmd.window.as_dict() if cmd.window is not None else None,
        "elapsed_ms": round(cmd.elapsed_s * 1000.0, 3),
    }


def state_json(cmd: Command, stamp_s: float | None) -> str:
    return json.dumps(state_dict(cmd, stamp_s), allow_nan=False)
