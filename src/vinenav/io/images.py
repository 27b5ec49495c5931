"""sensor_msgs Image / CompressedImage <-> numpy, for depth (uint16 mm) and colour (RGB uint8).

Works on any object with the message's fields (rosbags messages, rclpy/rospy messages),
so it needs neither ROS nor rosbags. Every problem is an :class:`ImageError` that says
what was wrong (encoding, size, step), so a caller can turn it into a stop with a reason.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from vinenav.errors import ImageError

#: Depth encodings: uint16 in depth units (mm unless told otherwise) or float metres.
DEPTH_ENCODINGS: tuple[str, ...] = ("16UC1", "mono16", "32FC1")
#: Colour encodings and the channel order each carries.
COLOR_ENCODINGS: tuple[str, ...] = ("rgb8", "bgr8", "rgba8", "bgra8")
_CHANNELS = {"16UC1": 1, "mono16": 1, "32FC1": 1, "rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4}
_ITEMSIZE = {"16UC1": 2, "mono16": 2, "32FC1": 4, "rgb8": 1, "bgr8": 1, "rgba8": 1, "bgra8": 1}
# ROS compressedDepth puts a 12-byte header (format enum + two float params) before the PNG.
_COMPRESSED_DEPTH_HEADER = 12


def is_depth_encoding(encoding: str) -> bool:
    return encoding in DEPTH_ENCODINGS


def is_color_encoding(encoding: str) -> bool:
    return encoding in COLOR_ENCODINGS


def _raw_array(msg: Any) -> np.ndarray:
    """The image's pixels as an (h, w[, c]) array, checking encoding, step and size."""
    enc = str(msg.encoding)
    if enc not in _CHANNELS:
        known = ", ".join(_CHANNELS)
        raise ImageError(f"unsupported image encoding {enc!r} (supported: {known})")
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if h <= 0 or w <= 0:
        raise ImageError(f"empty image {w}x{h}")
    row = w * _CHANNELS[enc] * _ITEMSIZE[enc]
    if step < row:
        raise ImageError(f"step {step} is smaller than a {enc} row of width {w} ({row} bytes)")
    data = np.frombuffer(
        bytes(msg.data) if not isinstance(msg.data, np.ndarray) else msg.data, np.uint8
    )
    if data.size != step * h:
        raise ImageError(
            f"data has {data.size} bytes, expected step*height = {step}*{h} = {step * h}"
        )
    rows = data.reshape(h, step)[:, :row]
    dtype: np.dtype[Any] = np.dtype(
        np.uint16 if _ITEMSIZE[enc] == 2 else np.float32 if _ITEMSIZE[enc] == 4 else np.uint8
    )
    if dtype.itemsize > 1:
        dtype = dtype.newbyteorder(">" if int(getattr(msg, "is_bigendian", 0)) else "<")
    arr = np.ascontiguousarray(rows).view(dtype).reshape(h, w, _CHANNELS[enc])
    return arr[:, :, 0] if _CHANNELS[enc] == 1 else arr


def depth_from_image(msg: Any, depth_unit_mm: float = 1.0) -> np.ndarray:
    """A depth Image to uint16 millimetres (``depth_unit_mm``: mm per count for 16-bit data)."""
    enc = str(msg.encoding)
    if not is_depth_encoding(enc):
        raise ImageError(
            f"depth image has encoding {enc!r}, expected one of {', '.join(DEPTH_ENCODINGS)}"
        )
    arr = _raw_array(msg)
    if enc == "32FC1":
        return _to_mm(arr.astype(np.float64) * 1000.0)
    if depth_unit_mm != 1.0:
        return _to_mm(arr.astype(np.float64) * depth_unit_mm)
    return arr.astype(np.uint16)


def _to_mm(mm: np.ndarray) -> np.ndarray:
    # NaN/inf (no return) and negative readings mean "no depth", which is 0 in 16UC1.
    mm = np.where(np.isfinite(mm) & (mm > 0), mm, 0.0)
    return np.clip(np.rint(mm), 0, 65535).astype(np.uint16)


def rgb_from_image(msg: Any) -> np.ndarray:
    """A colour Image (rgb8/bgr8/rgba8/bgra8) to an RGB uint8 array."""
    enc = str(msg.encoding)
    if not is_color_encoding(enc):
        raise ImageError(
            f"colour image has encoding {enc!r}, expected one of {', '.join(COLOR_ENCODINGS)}"
        )
    arr = _raw_array(msg)
    if enc.startswith("bgr"):
        arr = arr[:, :, 2::-1]
    return np.ascontiguousarray(arr[:, :, :3])


def depth_from_compressed(msg: Any, depth_unit_mm: float = 1.0) -> np.ndarray:
    """A ``compressedDepth`` CompressedImage (16UC1 PNG after a 12-byte header) to uint16 mm."""
    fmt = str(msg.format)
    if "compresseddepth" not in fmt.lower():
        raise ImageError(
            f"compressed depth has format {fmt!r}, expected '16UC1; compressedDepth png'"
        )
    if fmt.split(";")[0].strip() not in ("16UC1", "mono16"):
        raise ImageError(f"compressed depth format {fmt!r}: only 16-bit depth is supported")
    raw = np.frombuffer(bytes(msg.data), np.uint8)
    img = cv2.imdecode(raw[_COMPRESSED_DEPTH_HEADER:], cv2.IMREAD_UNCHANGED)
    if img is None or img.ndim != 2 or img.dtype != np.uint16:
        raise ImageError(
            f"compressed depth ({fmt!r}) does not decode to a 16-bit single-channel PNG"
        )
    if depth_unit_mm != 1.0:
        return _to_mm(img.astype(np.float64) * depth_unit_mm)
    return img


def rgb_from_compressed(msg: Any) -> np.ndarray:
    """A colour CompressedImage (jpeg/png) to RGB uint8.

    ``format`` is e.g. ``jpeg`` or ``rgb8; png compressed bgr8``: OpenCV decodes to BGR,
    which is what the compressor was given (image_transport converts to bgr8 first).
    """
    fmt = str(msg.format)
    raw = np.frombuffer(bytes(msg.data), np.uint8)
    img = cv2.imdecode(raw, cv2.IMREAD_COLOR) if raw.size else None
    if img is None:
        raise ImageError(f"compressed colour image ({fmt!r}, {raw.size} bytes) does not decode")
    if "rgb8" in fmt.split(";")[-1]:  # compressed as rgb8: decoded channels are already RGB
        return np.ascontiguousarray(img)
    return np.ascontiguousarray(img[:, :, ::-1])


def check_depth_array(depth: np.ndarray) -> None:
    if depth.ndim != 2 or depth.dtype != np.uint16:
        raise ImageError(f"depth must be HxW uint16, got {depth.shape} {depth.dtype}")


def check_rgb_array(rgb: np.ndarray) -> None:
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ImageError(f"colour must be HxWx3 uint8, got {rgb.shape} {rgb.dtype}")
