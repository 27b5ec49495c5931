"""The one sharpness measure: variance of the interior 4-neighbour Laplacian of the grey image."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vinenav.datasets.sharpness import sharpness
from vinenav.errors import FrameError


def test_sharpness_is_the_variance_of_the_laplacian() -> None:
    img = np.zeros((3, 4, 3), np.uint8)
    img[1, 1] = 10  # grey 10 (the weights sum to 1)
    # Interior Laplacians: at (1,1) -4 * 10 = -40, at (1,2) 10; variance of [-40, 10] = 625.
    assert sharpness(img) == pytest.approx(625.0)
    assert sharpness(img[..., 0]) == pytest.approx(625.0)  # the same frame as grey
    assert sharpness(np.full((5, 5, 3), 77, np.uint8)) == 0.0


def test_channel_order_weights_the_channels() -> None:
    img = np.zeros((3, 4, 3), np.uint8)
    img[1, 1, 0] = 100  # red in RGB order, blue in BGR order
    # grey at (1,1): 29.9 (RGB) or 11.4 (BGR); Laplacians [-4 g, g] -> variance 6.25 g^2.
    assert sharpness(img, "rgb") == pytest.approx(6.25 * 29.9**2, rel=1e-5)
    assert sharpness(img, "bgr") == pytest.approx(6.25 * 11.4**2, rel=1e-5)


def test_blur_ranks_lower() -> None:
    img = np.zeros((32, 32), np.uint8)
    img[::2] = 255
    assert sharpness(img) > sharpness(cv2.GaussianBlur(img, (0, 0), 2)) > 0


def test_equals_the_float64_numpy_definition() -> None:
    # The auto-labeller's threshold was set on this numpy definition; keep its scale.
    rgb = np.random.default_rng(3).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    g = rgb.astype(np.float64) @ np.array([0.299, 0.587, 0.114])
    lap = g[:-2, 1:-1] + g[2:, 1:-1] + g[1:-1, :-2] + g[1:-1, 2:] - 4.0 * g[1:-1, 1:-1]
    assert sharpness(rgb) == pytest.approx(float(lap.var()), rel=1e-6)


def test_bad_shapes_are_frame_errors() -> None:
    with pytest.raises(FrameError, match=r"expected an H x W or H x W x 3 image, got shape"):
        sharpness(np.zeros((5, 5, 4), np.uint8))
    with pytest.raises(FrameError, match=r"image 2 x 5 is too small for a Laplacian"):
        sharpness(np.zeros((2, 5, 3), np.uint8))
