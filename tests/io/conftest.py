"""Frames for the io tests: a corridor whose far end (the window) sits at a known column."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

H, W = 48, 64


def corridor(window_x: int, near_mm: int = 1000, far_mm: int = 7000) -> np.ndarray:
    """Depth (mm) of a lane whose far end is a 16 x 12 px box centred on column ``window_x``
    (rows 24-35, below the detector's sky cut). Around the box the depth falls off gently,
    40 mm per pixel from 3400 mm, so the box reads as a row end, not a hole in a near wall:
    the detector's window is the box, so d = window_x - W/2."""
    x0, x1, y0, y1 = window_x - 8, window_x + 8, 24, 36
    yy, xx = np.mgrid[0:H, 0:W]
    dx = np.maximum(np.maximum(x0 - xx, xx - (x1 - 1)), 0)
    dy = np.maximum(np.maximum(y0 - yy, yy - (y1 - 1)), 0)
    dist = np.maximum(dx, dy)
    return np.where(dist == 0, far_mm, np.maximum(near_mm, 3400 - 40 * dist)).astype(np.uint16)


def coloured(i: int) -> np.ndarray:
    """An RGB frame whose three channels differ, so a channel swap shows."""
    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[..., 0], rgb[..., 1], rgb[..., 2] = 10 + i, 100, 200
    rgb[: H // 2, : W // 2, 1] = 50  # a non-uniform corner: flips and transposes show too
    return rgb


@pytest.fixture
def make_frames() -> Callable[[int], list[tuple[float, np.ndarray, np.ndarray]]]:
    """``n`` frames 1/30 s apart from t = 100 s; the window alternates +16 px and -16 px."""

    def make(n: int) -> list[tuple[float, np.ndarray, np.ndarray]]:
        return [
            (100.0 + i / 30.0, corridor(48 if i % 2 == 0 else 16), coloured(i)) for i in range(n)
        ]

    return make
