"""Image preprocessing shared by training and inference (numpy/OpenCV only).

RGB uint8 H x W x 3 -> resize to the model's (height, width) with INTER_AREA ->
float32 in [0, 1] -> (x - mean) / std per channel -> 1 x 3 x H x W.
The parameters come from the model's JSON sidecar, so a model trained with other
statistics gets the matching input.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from vinenav.core.frames import check_rgb

IMAGENET_MEAN: tuple[float, float, float] = (0.485, 0.456, 0.406)
IMAGENET_STD: tuple[float, float, float] = (0.229, 0.224, 0.225)


def resize_rgb(rgb: np.ndarray, size_hw: Sequence[int]) -> np.ndarray:
    h, w = int(size_hw[0]), int(size_hw[1])
    if rgb.shape[0] == h and rgb.shape[1] == w:
        return rgb
    interp = cv2.INTER_AREA if rgb.shape[0] >= h else cv2.INTER_LINEAR
    return cv2.resize(rgb, (w, h), interpolation=interp)


def preprocess(
    rgb: np.ndarray,
    size_hw: Sequence[int],
    mean: Sequence[float] = IMAGENET_MEAN,
    std: Sequence[float] = IMAGENET_STD,
) -> np.ndarray:
    """One RGB frame to a 1 x 3 x H x W float32 tensor."""
    check_rgb(rgb)
    x = resize_rgb(rgb, size_hw).astype(np.float32) * np.float32(1.0 / 255.0)
    x -= np.asarray(mean, dtype=np.float32)
    x /= np.asarray(std, dtype=np.float32)
    return np.ascontiguousarray(x.transpose(2, 0, 1)[None])
