"""Overlay pictures: window in red, command arrow, invalid pixels black."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from vinenav.core.types import Command, Source, Window
from vinenav.viz.overlay import RED, colorize_depth, debug_image, draw_overlay, montage, write_rgb

SHAPE = (240, 320)


def test_colorize_depth_marks_invalid_black_and_orders_near_far() -> None:
    depth = np.zeros(SHAPE, np.uint16)
    depth[:, 100:200] = 1000
    depth[:, 200:] = 7000
    rgb = colorize_depth(depth, 8000)
    assert rgb.shape == (*SHAPE, 3) and rgb.dtype == np.uint8
    assert (rgb[:, :100] == 0).all()
    near, far = rgb[10, 150].astype(int), rgb[10, 250].astype(int)
    assert near[2] > near[0] and far[0] > far[2]  # turbo: near blue, far red


def test_window_rectangle_is_drawn_in_red() -> None:
    depth = np.full(SHAPE, 2000, np.uint16)
    win = Window(x=200, y=80, w=60, h=40, area=2400, d_px=70.0)
    cmd = Command(0.8, -0.2, Source.DEPTH, "window found", 70.0, win)
    image = draw_overlay(depth, cmd, 8000)
    assert image.shape == (*SHAPE, 3)
    assert tuple(image[90, 200]) == RED  # left edge of the rectangle
    assert tuple(image[80, 230]) == RED  # top edge
    assert tuple(image[90, 180]) != RED  # outside


def test_arrow_turns_with_the_command(tmp_path: Path) -> None:
    depth = np.full(SHAPE, 2000, np.uint16)
    left = draw_overlay(depth, Command(0.5, 1.0, Source.CNN, "cnn right 0.9"), 8000)
    right = draw_overlay(depth, Command(0.5, -1.0, Source.CNN, "cnn left 0.9"), 8000)
    base = colorize_depth(depth, 8000)
    # The arrow occupies the left half for angular > 0 (REP 103: left turn), the right half else.
    drawn_left = np.any(left != base, axis=2)[120:200]
    drawn_right = np.any(right != base, axis=2)[120:200]
    assert drawn_left[:, :150].sum() > drawn_left[:, 170:].sum()
    assert drawn_right[:, 170:].sum() > drawn_right[:, :150].sum()
    path = write_rgb(tmp_path / "sub" / "o.png", left)
    assert np.array_equal(cv2.imread(str(path))[:, :, ::-1], left)


def test_stop_draws_on_a_given_rgb_image() -> None:
    rgb = np.full((*SHAPE, 3), 90, np.uint8)
    image = draw_overlay(
        np.zeros(SHAPE, np.uint16), Command.stop("obstacle", Source.OBSTACLE), rgb=rgb
    )
    assert image is not rgb and (rgb == 90).all()  # the input is left untouched
    assert (image != 90).any()


DEBUG_WIN = Window(x=20, y=10, w=16, h=8, area=128, d_px=-12.0)
DEBUG_CMD = Command(0.9, 0.1, Source.DEPTH, "window found", d_px=-12.0, window=DEBUG_WIN)


def test_debug_image_draws_on_a_copy_of_the_colour_frame() -> None:
    rgb = np.full((48, 64, 3), 100, np.uint8)
    depth = np.full((48, 64), 3000, np.uint16)
    out = debug_image(rgb, DEBUG_CMD, depth)
    assert out.shape == (48, 64, 3) and out.dtype == np.uint8
    assert np.array_equal(out, draw_overlay(depth, DEBUG_CMD, rgb=rgb))
    assert (rgb == 100).all()  # the frame itself is left untouched


def test_debug_image_on_the_depth_when_the_sizes_differ() -> None:
    # The window is in depth pixels: drawn on the colourised depth, not on the larger colour.
    rgb = np.full((96, 128, 3), 100, np.uint8)
    depth = np.full((48, 64), 3000, np.uint16)
    out = debug_image(rgb, DEBUG_CMD, depth, 8000)
    assert np.array_equal(out, draw_overlay(depth, DEBUG_CMD, 8000))


def test_montage_scales_tiles_into_a_grid() -> None:
    tiles = [(f"t{i}", np.full((60, 80, 3), 40 * i, np.uint8)) for i in range(5)]
    grid = montage(tiles, columns=2, width=40)
    # 80 x 60 scaled to width 40 -> 40 x 30; 5 tiles in 2 columns -> 3 rows
    assert grid.shape == (90, 80, 3)
    assert tuple(grid[2, 42]) == (40, 40, 40)  # tile 1: row 0, column 1 (above its caption)
    assert tuple(grid[62, 2]) == (160, 160, 160)  # tile 4: row 2, column 0
    assert (grid[60:, 40:] == 0).all()  # the empty cell stays black


def test_montage_needs_a_picture() -> None:
    with pytest.raises(ValueError, match="a montage needs at least one picture"):
        montage([])
