"""The camera mount (:class:`vinenav.core.camera.CameraMount`) from a TF transform, without ROS.

The transform is the depth frame (an optical frame: x right, y down, z forward, REP 103's
``_optical`` convention) in a ground-level robot frame (x forward, y left, z up, on the
ground: ``base_footprint``, or a ``base_link`` that sits on the ground).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from vinenav.config import from_mapping
from vinenav.core.camera import CameraMount


def rotation(quaternion: Sequence[float]) -> np.ndarray:
    """The 3 x 3 rotation of a unit quaternion (x, y, z, w), as TF orders it."""
    x, y, z, w = (float(v) for v in quaternion)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not n > 0:
        raise ValueError(f"quaternion {tuple(quaternion)} has no length")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def mount_from_transform(translation: Sequence[float], quaternion: Sequence[float]) -> CameraMount:
    """Height (z), forward (x) and left (y) offsets of the optical centre; pitch: the optical
    axis above the horizontal (> 0 looks up); roll: the turn about the optical axis from the
    level image (> 0 tilts the right side down), as :func:`vinenav.core.camera.level_rays`
    undoes it. ConfigError (the key and its limit) where that is no valid mount."""
    r = rotation(quaternion)
    axis, right = r[:, 2], r[:, 0]
    pitch = math.degrees(math.atan2(axis[2], math.hypot(axis[0], axis[1])))
    # The level image's right and down axes: horizontal, and down in the pitch plane.
    level_right = np.cross(axis, (0.0, 0.0, 1.0))
    level_right /= np.linalg.norm(level_right)
    level_down = np.cross(axis, level_right)
    roll = math.degrees(math.atan2(float(right @ level_down), float(right @ level_right)))
    x, y, z = (float(v) for v in translation)
    values = {"height_m": z, "pitch_deg": pitch, "roll_deg": roll, "forward_m": x, "lateral_m": y}
    return from_mapping(CameraMount, values, "camera.mount")


def yaw_of(quaternion: Sequence[float]) -> float:
    """The heading (rad, REP 103: counter-clockwise from x) of an (x, y, z, w) orientation,
    as a nav_msgs/Odometry pose gives it."""
    r = rotation(quaternion)
    return math.atan2(float(r[1, 0]), float(r[0, 0]))
