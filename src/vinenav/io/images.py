"""THE sensor_msgs Image / CompressedImage codec: messages <-> numpy, for depth and colour.

Works on any object with the message's fields (rosbags, rclpy and rospy messages, or
:class:`ImageFields`, which the ROS nodes fill in), so it needs neither ROS nor rosbags; the
nodes, bag replay and recordings all decode here, with one set of encodings:

- depth: ``16UC1`` / ``mono16`` (millimetres, or counts of ``depth_unit_mm``) and ``32FC1``
  (metres), turned into the planner's depth by :func:`vinenav.core.frames.depth_mm` (beyond
  ``max_depth_mm``, NaN, inf, zero and negative: 0 = no reading);
- colour: ``rgb8``, ``bgr8``, ``rgba8``, ``bgra8``, returned as RGB uint8 (alpha dropped).

Every problem is an :class:`ImageError` whose text names the stream and what was wrong
(encoding, size, step), so a caller can turn it into a stop with a reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vinenav.core.frames import UINT16_MAX_MM, check_rgb, depth_mm
from vinenav.errors import ImageError

#: Depth encodings and their pixel type: uint16 depth units (mm by default) or float metres.
DEPTH_ENCODINGS: dict[str, type[np.generic]] = {
    "16UC1": np.uint16,
    "mono16": np.uint16,
    "32FC1": np.float32,
}
#: Colour encodings and their channel count; bgr* are reversed to the planner's RGB order.
COLOR_ENCODINGS: dict[str, int] = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4}

# ROS compressedDepth puts a 12-byte header (format enum + two float params) before the PNG.
_COMPRESSED_DEPTH_HEADER = 12


@dataclass(frozen=True)
class ImageFields:
    """The fields of a sensor_msgs/Image, middleware-free (what the ROS nodes copy out)."""

    encoding: str
    height: int
    width: int
    step: int
    data: bytes | bytearray | memoryview | Any
    is_bigendian: bool = False
    stamp_s: float = 0.0
    frame_id: str = ""

    @classmethod
    def of(cls, msg: Any, stamp_s: float) -> ImageFields:
        """The fields of any sensor_msgs/Image (rclpy, rospy, rosbags), with its stamp in
        seconds (each middleware spells its header stamp differently)."""
        return cls(
            msg.encoding,
            msg.height,
            msg.width,
            msg.step,
            msg.data,
            bool(msg.is_bigendian),
            stamp_s,
            msg.header.frame_id,
        )


def is_depth_encoding(encoding: str) -> bool:
    return encoding in DEPTH_ENCODINGS


def is_color_encoding(encoding: str) -> bool:
    return encoding in COLOR_ENCODINGS


def _buffer(data: Any) -> np.ndarray:
    try:
        return np.frombuffer(data, dtype=np.uint8)
    except TypeError:  # a list of ints (some message libraries, test doubles)
        return np.frombuffer(bytes(data), dtype=np.uint8)


def _pixels(msg: Any, stream: str, dtype: type[np.generic], channels: int) -> np.ndarray:
    """The pixels as an (h, w, channels) array in native byte order, after checking the
    layout (size, step, data length)."""
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if h <= 0 or w <= 0:
        raise ImageError(f"{stream} image: empty ({w}x{h})")
    bpp = channels * np.dtype(dtype).itemsize
    row = w * bpp
    if step < row:
        raise ImageError(
            f"{stream} image: step {step} is less than width {w} x {bpp} bytes = {row}"
        )
    buf = _buffer(msg.data)
    if buf.size != step * h:
        raise ImageError(
            f"{stream} image: {buf.size} bytes of data, expected step {step} x height {h} = "
            f"{step * h}"
        )
    rows = np.ascontiguousarray(buf.reshape(h, step)[:, :row])
    wire = np.dtype(dtype)
    if wire.itemsize > 1:
        wire = wire.newbyteorder(">" if bool(getattr(msg, "is_bigendian", False)) else "<")
    return rows.view(wire).reshape(h, w, channels)


def depth_from_image(
    msg: Any, max_depth_mm: int = UINT16_MAX_MM, depth_unit_mm: float = 1.0
) -> np.ndarray:
    """A depth Image as the planner's depth: H x W uint16 mm, 0 = no reading.

    ``max_depth_mm``: the camera's range (the planner applies its own again, so a reader
    that does not know it may leave the default); ``depth_unit_mm``: mm per count of 16-bit
    data (32FC1 is always metres).
    """
    enc = str(msg.encoding)
    if enc not in DEPTH_ENCODINGS:
        known = ", ".join(DEPTH_ENCODINGS)
        raise ImageError(f"depth image: encoding '{enc}' is not supported ({known})")
    dtype = DEPTH_ENCODINGS[enc]
    # Native byte order, and a copy the message no longer owns.
    values = _pixels(msg, "depth", dtype, 1)[:, :, 0].astype(dtype)
    unit = None if dtype is np.float32 else depth_unit_mm
    return depth_mm(values, max_depth_mm, unit_mm=unit)


def rgb_from_image(msg: Any) -> np.ndarray:
    """A colour Image (rgb8/bgr8/rgba8/bgra8) as H x W x 3 uint8 in RGB order."""
    enc = str(msg.encoding)
    if enc not in COLOR_ENCODINGS:
        known = ", ".join(COLOR_ENCODINGS)
        raise ImageError(f"colour image: encoding '{enc}' is not supported ({known})")
    arr = _pixels(msg, "colour", np.uint8, COLOR_ENCODINGS[enc])
    if enc.startswith("bgr"):
        arr = arr[:, :, 2::-1]
    return np.ascontiguousarray(arr[:, :, :3])


def depth_from_compressed(
    msg: Any, max_depth_mm: int = UINT16_MAX_MM, depth_unit_mm: float = 1.0
) -> np.ndarray:
    """A ``compressedDepth`` CompressedImage (16UC1 PNG after a 12-byte header) as the
    planner's depth (see :func:`depth_from_image`)."""
    fmt = str(msg.format)
    if "compresseddepth" not in fmt.lower():
        raise ImageError(
            f"compressed depth has format {fmt!r}, expected '16UC1; compressedDepth png'"
        )
    if fmt.split(";")[0].strip() not in ("16UC1", "mono16"):
        raise ImageError(f"compressed depth format {fmt!r}: only 16-bit depth is supported")
    raw = _buffer(msg.data)
    img = cv2.imdecode(raw[_COMPRESSED_DEPTH_HEADER:], cv2.IMREAD_UNCHANGED)
    if img is None or img.ndim != 2 or img.dtype != np.uint16:
        raise ImageError(
            f"compressed depth ({fmt!r}) does not decode to a 16-bit single-channel PNG"
        )
    return depth_mm(img, max_depth_mm, unit_mm=depth_unit_mm)


def rgb_from_compressed(msg: Any) -> np.ndarray:
    """A colour CompressedImage (jpeg/png) to RGB uint8.

    ``format`` is e.g. ``jpeg`` or ``rgb8; png compressed bgr8``: OpenCV decodes to BGR,
    which is what the compressor was given (image_transport converts to bgr8 first).
    """
    fmt = str(msg.format)
    raw = _buffer(msg.data)
    img = cv2.imdecode(raw, cv2.IMREAD_COLOR) if raw.size else None
    if img is None:
        raise ImageError(f"compressed colour image ({fmt!r}, {raw.size} bytes) does not decode")
    if "rgb8" in fmt.split(";")[-1]:  # compressed as rgb8: decoded channels are already RGB
        return np.ascontiguousarray(img)
    return np.ascontiguousarray(img[:, :, ::-1])


def rgb_to_fields(rgb: np.ndarray, stamp_s: float = 0.0, frame_id: str = "") -> ImageFields:
    """An RGB array as rgb8 image fields (the nodes' debug image)."""
    check_rgb(rgb)
    h, w = rgb.shape[:2]
    data = np.ascontiguousarray(rgb).tobytes()
    return ImageFields("rgb8", h, w, w * 3, data, False, stamp_s, frame_id)


_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _png_cut_short(data: bytes) -> bool:
    """True for a PNG whose chunks end before ``IEND`` (a truncated file); other files,
    PNG or not, are left to the decoder."""
    if not data.startswith(_PNG_SIGNATURE):
        return False
    at = len(_PNG_SIGNATURE)
    while at + 8 <= len(data):
        length = int.from_bytes(data[at : at + 4], "big")
        kind = data[at + 4 : at + 8]
        at += 12 + length  # length, type, data, CRC
        if kind == b"IEND":
            return at > len(data)
    return True


def read_depth_png(path: Path) -> np.ndarray:
    """A 16-bit single-channel depth PNG (mm) as H x W uint16, or an ImageError naming the
    file. The readings are returned as stored (the planner applies the depth policy)."""
    if path.is_dir():
        raise ImageError(f"{path}: is a directory, not a depth PNG")
    if not path.is_file():
        raise ImageError(f"{path}: no such file")
    data = path.read_bytes()
    if _png_cut_short(data):  # said here, before libpng prints its own "Read Error" line
        raise ImageError(f"{path}: a PNG cut short (it ends before its last chunk)")
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ImageError(f"{path}: not an image OpenCV can read")
    if image.dtype != np.uint16 or image.ndim != 2:
        channels = 1 if image.ndim == 2 else image.shape[2]
        raise ImageError(
            f"{path}: not a 16-bit single-channel depth PNG "
            f"(got {image.dtype}, {channels} channel{'s' if channels != 1 else ''})"
        )
    return image
