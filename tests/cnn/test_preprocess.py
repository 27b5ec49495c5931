"""Preprocessing shared by training and inference, checked against hand-worked values."""

from __future__ import annotations

import numpy as np
import pytest

from vinenav.cnn.preprocess import preprocess
from vinenav.errors import FrameError


def test_constant_image_normalises_per_channel() -> None:
    rgb = np.zeros((4, 6, 3), np.uint8)
    rgb[..., 0], rgb[..., 1], rgb[..., 2] = 255, 51, 0
    x = preprocess(rgb, (2, 3), mean=(0.5, 0.2, 0.0), std=(0.5, 0.1, 1.0))
    assert x.shape == (1, 3, 2, 3)
    assert x.dtype == np.float32
    # (1.0 - 0.5) / 0.5 = 1; (0.2 - 0.2) / 0.1 = 0; (0 - 0) / 1 = 0
    np.testing.assert_allclose(x[0, 0], 1.0, atol=1e-6)
    np.testing.assert_allclose(x[0, 1], 0.0, atol=1e-5)
    np.testing.assert_allclose(x[0, 2], 0.0, atol=1e-6)


def test_channel_order_is_rgb_planes() -> None:
    rgb = np.zeros((2, 2, 3), np.uint8)
    rgb[..., 2] = 255  # blue only
    x = preprocess(rgb, (2, 2), mean=(0, 0, 0), std=(1, 1, 1))
    assert x[0, 2].min() == 1.0 and x[0, :2].max() == 0.0


@pytest.mark.parametrize(
    ("frame", "message"),
    [
        (np.zeros((4, 4, 3), np.float32), "must be uint8, got float32"),
        (np.zeros((4, 4), np.uint8), r"must be H x W x 3, got shape \(4, 4\)"),
        ([[0]], "must be a numpy array, got list"),
    ],
)
def test_bad_frames_are_refused(frame: object, message: str) -> None:
    with pytest.raises(FrameError, match=message):
        preprocess(frame, (2, 2))  # type: ignore[arg-type]
