"""The simulated D435i: depth is metric, pixels land where the pinhole model says."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from vinenav.core.camera import CameraConfig, Intrinsics
from vinenav.core.frames import depth_mm
from vinenav.sim.camera import CameraPose, RgbdCamera, camera_axes, project, scaled

pytestmark = pytest.mark.sim

ORIGIN = CameraPose(0.0, 0.0, 0.0, yaw=0.0)
WALL = '<geom type="box" size="0.01 20 20" pos="3.01 0 0" rgba="0.5 0.5 0.5 1"/>'
# Emissive 4 cm square facing the camera at 2 m: right 0.5 m, up 0.3 m in camera terms.
MARKER = '<geom type="box" size="0.001 0.02 0.02" pos="2 -0.5 0.3" material="red"/>'


def _centroid(mask: np.ndarray) -> tuple[float, float]:
    ys, xs = np.nonzero(mask)
    assert xs.size > 20
    # Pixel indices are centres; OpenCV's cx/cy count from the top-left corner.
    return float(xs.mean()) + 0.5, float(ys.mean()) + 0.5


@pytest.mark.parametrize("aligned", [True, False])
def test_wall_reads_its_distance_at_every_pixel(
    aligned: bool, make_scene: Callable[..., Any]
) -> None:
    with RgbdCamera(make_scene(WALL), aligned=aligned) as cam:
        _, depth = cam.render(ORIGIN)
    assert depth is not None
    assert depth.shape == (480, 640)
    np.testing.assert_allclose(depth, 3.0, atol=0.002)
    mm = depth_mm(depth, 8000)
    assert mm.dtype == np.uint16
    assert np.all(np.abs(mm.astype(int) - 3000) <= 2)


def test_marker_lands_at_its_pinhole_pixel_in_colour(make_scene: Callable[..., Any]) -> None:
    # Table 4 colour: u = 617.4224 * 0.5/2 + 316.7224, v = 617.7900 * (-0.3/2) + 244.2188
    with RgbdCamera(make_scene(MARKER), aligned=True) as cam:
        rgb, _ = cam.render(ORIGIN)
    u, v = _centroid((rgb[..., 0] > 200) & (rgb[..., 1] < 60))
    assert u == pytest.approx(471.078, abs=0.75)
    assert v == pytest.approx(151.550, abs=0.75)


def test_marker_lands_at_its_pinhole_pixel_in_depth(make_scene: Callable[..., Any]) -> None:
    # Table 4 depth: u = 387.3425 * 0.25 + 321.9107, v = 387.3425 * (-0.15) + 236.7591
    far = '<geom type="box" size="0.01 20 20" pos="6 0 0" rgba="0.5 0.5 0.5 1"/>'
    with RgbdCamera(make_scene(MARKER + far), aligned=False) as cam:
        _, depth = cam.render(ORIGIN)
    assert depth is not None
    u, v = _centroid(depth < 3.0)
    assert u == pytest.approx(418.746, abs=0.75)
    assert v == pytest.approx(178.658, abs=0.75)


def test_project_matches_hand_computed_pinhole() -> None:
    intr = CameraConfig().color
    u, v, z = project(ORIGIN, intr, np.array([2.0, -0.5, 0.3]))
    assert (u, v, z) == pytest.approx((471.078, 151.550, 2.0), abs=1e-3)


def test_camera_axes_for_a_left_turn_and_downward_pitch() -> None:
    axes = camera_axes(math.pi / 2, 0.0)  # looking along +y (turned left by 90 deg)
    np.testing.assert_allclose(axes[:, 0], [1.0, 0.0, 0.0], atol=1e-12)  # right of +y is +x
    np.testing.assert_allclose(-axes[:, 2], [0.0, 1.0, 0.0], atol=1e-12)  # forward
    down = camera_axes(0.0, -math.pi / 2)
    np.testing.assert_allclose(-down[:, 2], [0.0, 0.0, -1.0], atol=1e-12)


def test_scaled_intrinsics_squash_like_a_resize() -> None:
    s = scaled(Intrinsics(width=640, height=480, fx=600.0, fy=500.0, cx=320.0, cy=240.0), 224, 224)
    assert (s.width, s.height) == (224, 224)
    assert (s.fx, s.fy, s.cx, s.cy) == pytest.approx((210.0, 700.0 / 3.0, 112.0, 112.0))


def test_render_size_beyond_the_offscreen_buffer_is_refused(make_scene: Callable[..., Any]) -> None:
    with pytest.raises(
        ValueError, match=r"render size 640x480 exceeds the model's offscreen buffer 320x240"
    ):
        RgbdCamera(make_scene(WALL, size=(320, 240)))


def test_closed_camera_refuses_to_render(make_scene: Callable[..., Any]) -> None:
    cam = RgbdCamera(make_scene(WALL))
    cam.close()
    cam.close()  # closing twice is harmless
    with pytest.raises(RuntimeError, match="the camera has been closed"):
        cam.render(ORIGIN)
