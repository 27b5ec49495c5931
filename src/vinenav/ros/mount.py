"""The camera mount (:class:`vinenav.core.camera.CameraMount`) from a TF transform, without ROS.

The transform is the depth frame (an optical frame: x right, y down, z forward, REP 103's
``_optical`` convention) in a ground-level robot frame (x forward, y left, z up, on the
ground: ``base_footprint``, or a ``base_link`` that sits on the ground).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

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
    axis above the horizontal (> 0 looks up); roll: the image's right axis below the
    horizontal (> 0 tilts the right side down). ConfigError where that is no valid mount."""
    r = rotation(quaternion)
    axis, right = r[:, 2], r[:, 0]
    pitch = math.degrees(math.atan2(axis[2], math.hypot(axis[0], axis[1])))
    roll = math.degrees(math.asin(max(-1.0, min(1.0, -right[2]))))
    x, y, z = (float(v) for v in translation)
    return CameraMount(height_m=z, pitch_deg=pitch, roll_deg=roll, forward_m=x, lateral_m=y)
