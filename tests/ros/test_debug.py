from __future__ import annotations

import numpy as np
import pytest

from vinenav.core.types import Command, Source, Window
from vinenav.ros.debug import _fallback, debug_image

WIN = Window(x=20, y=10, w=16, h=8, area=128, d_px=-12.0)
CMD = Command(0.9, 0.1, Source.DEPTH, "window found", d_px=-12.0, window=WIN)


def test_debug_image_on_the_colour_frame() -> None:
    rgb = np.full((48, 64, 3), 100, np.uint8)
    depth = np.full((48, 64), 3000, np.uint16)
    out = debug_image(rgb, CMD, depth)
    assert out.shape == (48, 64, 3) and out.dtype == np.uint8
    assert (out != 100).any()  # something was drawn...
    assert (rgb == 100).all()  # ...on a copy


def test_debug_image_falls_back_to_depth_when_sizes_differ() -> None:
    pytest.importorskip("vinenav.viz.overlay")
    rgb = np.full((96, 128, 3), 100, np.uint8)
    depth = np.full((48, 64), 3000, np.uint16)
    out = debug_image(rgb, CMD, depth)
    assert out.shape == (48, 64, 3)  # window pixels are depth pixels: drawn on the depth


def test_fallback_scales_the_window_to_the_colour_frame() -> None:
    rgb = np.zeros((96, 128, 3), np.uint8)
    out = _fallback(rgb, CMD, (48, 64))
    # depth (x=20, y=10) at twice the resolution: the rectangle's corner is at (40, 20)
    assert tuple(out[20, 40]) == (0, 220, 0)
    assert tuple(out[10, 20]) == (0, 0, 0)
    # the centre line at column 64
    assert tuple(out[50, 64]) == (255, 255, 255)
