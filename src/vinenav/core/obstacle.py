"""Obstacle stop: too many near pixels in a central region of interest.

The ROI stops above the bottom of the image on purpose: with the camera 0.4-0.6 m above the
ground (a Jackal), the ground in the lowest rows is nearer than any useful stop distance.
With the default ROI (rows 20-70 %) and the D435i's 87 x 58 deg depth field of view, the
nearest ground inside the ROI is >= 1.5 m away for a level camera at 0.4 m, beyond
``near_mm`` = 800 mm.
"""

from __future__ import annotations

import numpy as np

from vinenav.core.settings import ObstacleConfig


def roi_bounds(shape: tuple[int, int], cfg: ObstacleConfig) -> tuple[int, int, int, int]:
    """(row0, row1, col0, col1) of the ROI in a frame of ``shape`` (never empty)."""
    height, width = shape
    r0, r1 = (int(round(f * height)) for f in cfg.roi_y)
    c0, c1 = (int(round(f * width)) for f in cfg.roi_x)
    r0, c0 = min(max(r0, 0), height - 1), min(max(c0, 0), width - 1)
    return r0, max(r1, r0 + 1), c0, max(c1, c0 + 1)


def check_obstacle(depth_mm: np.ndarray, cfg: ObstacleConfig) -> tuple[bool, int]:
    """(stop?, number of valid ROI pixels nearer than ``near_mm``)."""
    if not cfg.enabled:
        return False, 0
    r0, r1, c0, c1 = roi_bounds(depth_mm.shape[:2], cfg)
    roi = depth_mm[r0:r1, c0:c1]
    # Invalid pixels (0) are unknown, not near.
    near = int(np.count_nonzero((roi > 0) & (roi < cfg.near_mm)))
    return near > cfg.min_pixels, near
