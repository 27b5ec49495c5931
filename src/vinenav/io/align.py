"""Depth aligned to colour with numpy: each depth pixel is deprojected, moved into the colour
camera and projected again (pinhole model; RealSense depth has no distortion and the D435
colour distortion is a fraction of a pixel, so both are ignored)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Pinhole:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def same_as(self, other: Pinhole) -> bool:
        return (self.width, self.height, self.fx, self.fy, self.cx, self.cy) == (
            other.width,
            other.height,
            other.fx,
            other.fy,
            other.cx,
            other.cy,
        )


def align_depth_to_color(
    depth_mm: np.ndarray,
    depth_cam: Pinhole,
    color_cam: Pinhole,
    rotation: np.ndarray,
    translation_m: np.ndarray,
) -> np.ndarray:
    """Depth (uint16 mm) re-rendered in the colour camera; 0 where nothing projects.

    ``rotation`` (3x3) and ``translation_m`` (3) take depth-camera points to the colour
    camera. Where several depth pixels land on one colour pixel the nearest wins.
    """
    if depth_mm.shape != (depth_cam.height, depth_cam.width):
        raise ValueError(
            f"depth is {depth_mm.shape}, the depth camera {depth_cam.height}x{depth_cam.width}"
        )
    v, u = np.nonzero(depth_mm)
    z = depth_mm[v, u].astype(np.float64) / 1000.0
    pts = np.stack(
        [(u - depth_cam.cx) / depth_cam.fx * z, (v - depth_cam.cy) / depth_cam.fy * z, z], axis=0
    )
    moved = np.asarray(rotation, np.float64).reshape(3, 3) @ pts + np.asarray(
        translation_m, np.float64
    ).reshape(3, 1)
    zc = moved[2]
    ahead = zc > 1e-6
    uc = np.rint(color_cam.fx * moved[0, ahead] / zc[ahead] + color_cam.cx).astype(np.int64)
    vc = np.rint(color_cam.fy * moved[1, ahead] / zc[ahead] + color_cam.cy).astype(np.int64)
    mm = np.rint(zc[ahead] * 1000.0)
    inside = (
        (uc >= 0) & (uc < color_cam.width) & (vc >= 0) & (vc < color_cam.height) & (mm <= 65535)
    )
    flat = np.full(color_cam.height * color_cam.width, np.iinfo(np.int64).max, np.int64)
    np.minimum.at(flat, vc[inside] * color_cam.width + uc[inside], mm[inside].astype(np.int64))
    flat[flat == np.iinfo(np.int64).max] = 0
    return flat.reshape(color_cam.height, color_cam.width).astype(np.uint16)
