"""Building the messages vinenav writes: headers, images (raw and compressed), camera info,
commands."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from vinenav.core.camera import Intrinsics
from vinenav.core.types import Command
from vinenav.errors import BagError
from vinenav.io.bags.family import TWIST_STAMPED, BagFamily


def header(ts: Any, family: BagFamily, stamp_s: float, frame_id: str, seq: int) -> Any:
    """A std_msgs/Header (ROS 1 has a ``seq``, ROS 2 does not)."""
    sec = int(np.floor(stamp_s))
    nsec = int(round((stamp_s - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    time = ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
    header_cls = ts.types["std_msgs/msg/Header"]
    if family is BagFamily.ROS1:
        return header_cls(seq=seq, stamp=time, frame_id=frame_id)
    return header_cls(stamp=time, frame_id=frame_id)


def image_message(
    ts: Any,
    family: BagFamily,
    array: np.ndarray,
    encoding: str,
    stamp_s: float,
    frame_id: str = "camera_color_optical_frame",
    seq: int = 0,
) -> Any:
    """A sensor_msgs/Image of an array (depth uint16/float32; colour uint8, ``encoding`` order)."""
    arr = np.ascontiguousarray(array)
    if arr.dtype.byteorder == ">":
        arr = arr.astype(arr.dtype.newbyteorder("<"))
    h, w = arr.shape[:2]
    channels = 1 if arr.ndim == 2 else arr.shape[2]
    step = w * channels * arr.dtype.itemsize
    return ts.types["sensor_msgs/msg/Image"](
        header=header(ts, family, stamp_s, frame_id, seq),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=step,
        data=np.frombuffer(arr.tobytes(), np.uint8),
    )


def compressed_message(
    ts: Any, family: BagFamily, array: np.ndarray, depth: bool, stamp_s: float, seq: int = 0
) -> Any:
    """A sensor_msgs/CompressedImage as image_transport writes it (PNG; compressedDepth header)."""
    if depth:
        ok, png = cv2.imencode(".png", array)
        data = np.zeros(12, np.uint8).tobytes() + png.tobytes()
        fmt = "16UC1; compressedDepth png"
    else:
        ok, png = cv2.imencode(".png", np.ascontiguousarray(array[:, :, ::-1]))
        data = png.tobytes()
        fmt = "rgb8; png compressed bgr8"
    if not ok:  # pragma: no cover - OpenCV encodes any uint8/uint16 image
        raise BagError("PNG encoding failed")
    return ts.types["sensor_msgs/msg/CompressedImage"](
        header=header(ts, family, stamp_s, "camera", seq),
        format=fmt,
        data=np.frombuffer(data, np.uint8),
    )


def twist_stamped(
    ts: Any, family: BagFamily, cmd: Command, stamp_s: float, frame_id: str, seq: int
) -> Any:
    """A geometry_msgs/TwistStamped of a command (linear.x, angular.z)."""
    vec = ts.types["geometry_msgs/msg/Vector3"]
    twist = ts.types["geometry_msgs/msg/Twist"](
        linear=vec(x=float(cmd.linear_m_s), y=0.0, z=0.0),
        angular=vec(x=0.0, y=0.0, z=float(cmd.angular_rad_s)),
    )
    return ts.types[TWIST_STAMPED](header=header(ts, family, stamp_s, frame_id, seq), twist=twist)


def camera_info_message(
    ts: Any, family: BagFamily, intr: Intrinsics, stamp_s: float, frame_id: str, seq: int = 0
) -> Any:
    """A sensor_msgs/CameraInfo of pinhole intrinsics (no distortion: plumb_bob, zeros)."""
    k = np.array([intr.fx, 0.0, intr.cx, 0.0, intr.fy, intr.cy, 0.0, 0.0, 1.0])
    p = np.array([intr.fx, 0.0, intr.cx, 0.0, 0.0, intr.fy, intr.cy, 0.0, 0.0, 0.0, 1.0, 0.0])
    roi = ts.types["sensor_msgs/msg/RegionOfInterest"](
        x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
    )
    values = {"d": np.zeros(5), "k": k, "r": np.eye(3).ravel(), "p": p}
    if family is BagFamily.ROS1:
        values = {name.upper(): value for name, value in values.items()}
    return ts.types["sensor_msgs/msg/CameraInfo"](
        header=header(ts, family, stamp_s, frame_id, seq),
        height=intr.height,
        width=intr.width,
        distortion_model="plumb_bob",
        binning_x=0,
        binning_y=0,
        roi=roi,
        **values,
    )
