"""The one camera type: intrinsics, resizing, the mount and the rolled back-projection."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vinenav.config import ConfigError, from_mapping
from vinenav.core.camera import (
    CameraConfig,
    CameraMount,
    Intrinsics,
    frame_intrinsics,
    level_rays,
    scaled,
)

ROUND = Intrinsics(width=640, height=480, fx=500.0, fy=500.0, cx=320.0, cy=240.0)


def test_default_mount_is_the_simulators() -> None:
    mount = CameraConfig().mount
    assert (mount.height_m, mount.pitch_deg, mount.roll_deg) == (0.45, 0.0, 0.0)
    assert (mount.forward_m, mount.lateral_m) == (0.20, 0.0)


def test_mount_is_read_from_the_camera_section() -> None:
    cam = from_mapping(CameraConfig, {"mount": {"height_m": 0.6, "roll_deg": -3.0}})
    assert cam.mount == CameraMount(height_m=0.6, roll_deg=-3.0)
    with pytest.raises(ConfigError, match=r"mount\.roll_deg: 50\.0 is above the maximum 45\.0"):
        from_mapping(CameraConfig, {"mount": {"roll_deg": 50.0}})


def test_frame_intrinsics_follow_the_alignment() -> None:
    cam = CameraConfig()
    assert frame_intrinsics(cam) == cam.color
    assert frame_intrinsics(replace(cam, aligned=False)) == cam.depth


def test_scaled_halves_the_focal_length_and_principal_point() -> None:
    half = scaled(ROUND, 320, 240)
    assert (half.width, half.height, half.fx, half.fy, half.cx, half.cy) == (
        320,
        240,
        250.0,
        250.0,
        160.0,
        120.0,
    )


def test_level_rays_unrolled_and_rolled() -> None:
    rows, cols = np.array([240, 440]), np.array([320, 570])
    right, down = level_rays(ROUND, rows, cols, 0.0)
    # (u - cx) / fx per column, (v - cy) / fy per row: exactly, with no roll.
    assert right.tolist() == [[0.0, 0.5], [0.0, 0.5]]
    assert down.tolist() == [[0.0, 0.0], [0.4, 0.4]]
    right, down = level_rays(ROUND, rows, cols, 30.0)
    # Right side down by 30 deg: (0.5, 0) -> (0.5 cos 30, 0.5 sin 30) = (0.4330, 0.25);
    # (0, 0.4) -> (-0.4 sin 30, 0.4 cos 30) = (-0.2, 0.3464).
    c = math.cos(math.radians(30.0))
    assert right[0, 1] == pytest.approx(0.5 * c) and down[0, 1] == pytest.approx(0.25)
    assert right[1, 0] == pytest.approx(-0.2) and down[1, 0] == pytest.approx(0.4 * c)
