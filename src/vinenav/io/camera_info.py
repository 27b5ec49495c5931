"""Camera intrinsics from the files and messages other tools write, as :class:`Intrinsics`.

Accepted, one camera per file or message:

* a camera_info YAML as ROS ``camera_calibration_parsers`` writes it: ``image_width``,
  ``image_height``, ``camera_matrix: {rows: 3, cols: 3, data: [fx, 0, cx, 0, fy, cy, 0, 0, 1]}``;
* a ``sensor_msgs/CameraInfo`` as a mapping (``ros2 topic echo``, YAML or JSON; ROS 1 capitals
  too): ``width``, ``height``, ``k`` / ``K`` (the same nine numbers, row-major);
* RealSense intrinsics (the SDK's ``rs2_intrinsics``, realsense-ros' JSON): ``width``,
  ``height``, ``fx``, ``fy``, ``ppx`` / ``cx``, ``ppy`` / ``cy``.

Distortion is not read: the planner back-projects with the pinhole model (the D435i's depth
stream has none; its colour stream's is small, and aligned depth is already rectified).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from vinenav.core.camera import Intrinsics
from vinenav.errors import ConfigError


def _number(data: Mapping[str, Any], keys: Sequence[str], where: str) -> float | None:
    for key in keys:
        if key in data:
            value = data[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{where}: {key} is {value!r}, not a number")
            if not math.isfinite(float(value)):
                raise ConfigError(f"{where}: {key} is {value!r}, not a finite number")
            return float(value)
    return None


def _matrix(data: Mapping[str, Any]) -> tuple[str, Any] | None:
    for key in ("camera_matrix", "k", "K"):
        if key in data:
            value = data[key]
            if key == "camera_matrix" and isinstance(value, Mapping):
                value = value.get("data")
            return key, value
    return None


def intrinsics_from_mapping(data: Any, where: str = "camera info") -> Intrinsics:
    """The intrinsics in ``data`` (one of the layouts above); ConfigError names what is wrong."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: expected a mapping of camera parameters, got {data!r:.60}")
    width = _number(data, ("image_width", "width"), where)
    height = _number(data, ("image_height", "height"), where)
    if width is None or height is None:
        raise ConfigError(f"{where}: no image size (image_width/image_height or width/height)")
    found = _matrix(data)
    if found is not None:
        key, k = found
        if (
            not isinstance(k, Sequence)
            or isinstance(k, str)
            or len(k) != 9
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in k)
        ):
            raise ConfigError(f"{where}: {key} must hold 9 numbers (row-major 3x3), got {k!r:.80}")
        fx, cx, fy, cy = float(k[0]), float(k[2]), float(k[4]), float(k[5])
    else:
        values = [
            _number(data, keys, where) for keys in (("fx",), ("fy",), ("ppx", "cx"), ("ppy", "cy"))
        ]
        if any(v is None for v in values):
            raise ConfigError(
                f"{where}: no camera matrix (camera_matrix.data, k/K, or fx, fy, ppx/cx, ppy/cy)"
            )
        fx, fy, cx, cy = (float(v) for v in values)  # type: ignore[arg-type]
    if width != int(width) or height != int(height) or width <= 0 or height <= 0:
        raise ConfigError(
            f"{where}: image size {width:g} x {height:g} is not positive whole pixels"
        )
    if not (fx > 0 and fy > 0):
        raise ConfigError(f"{where}: focal lengths fx {fx:g}, fy {fy:g} must be positive")
    return Intrinsics(width=int(width), height=int(height), fx=fx, fy=fy, cx=cx, cy=cy)


def read_camera_info(path: str | Path) -> Intrinsics:
    """The intrinsics in a camera_info YAML or a JSON file (``.json``: read as JSON)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read camera info ({exc.strerror or exc})") from exc
    try:
        data = json.loads(text) if p.suffix.lower() == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"{p}: not a camera info file ({first})") from exc
    return intrinsics_from_mapping(data, str(p))


def intrinsics_from_message(msg: Any) -> Intrinsics:
    """The intrinsics of a ``sensor_msgs/CameraInfo`` message (ROS 1 ``K`` or ROS 2 ``k``)."""
    k = getattr(msg, "k", None)
    if k is None:
        k = getattr(msg, "K", None)
    if k is None:
        raise ConfigError("CameraInfo message: no k / K camera matrix")
    data = {"width": int(msg.width), "height": int(msg.height), "k": [float(v) for v in k]}
    return intrinsics_from_mapping(data, "CameraInfo message")


def as_record(intr: Intrinsics, source: str) -> dict[str, Any]:
    """What the commands print: which camera model was used, and its numbers."""
    return {
        "source": source,
        "fx": intr.fx,
        "fy": intr.fy,
        "cx": intr.cx,
        "cy": intr.cy,
        "width": intr.width,
        "height": intr.height,
    }
