"""The CNN backup on the robot, torch-free: the ONNX runtime, its sidecar and the one
preprocessing."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vinenav._lazy import attach

if TYPE_CHECKING:
    from vinenav.cnn.preprocess import IMAGENET_MEAN, IMAGENET_STD, check_rgb, preprocess
    from vinenav.cnn.runtime import DEFAULT_MODEL, OnnxClassifier, load_classifier, onnx_logits
    from vinenav.cnn.sidecar import read_sidecar, sidecar_path, validate_sidecar, write_sidecar
    from vinenav.errors import ModelError

__all__ = [
    "DEFAULT_MODEL",
    "IMAGENET_MEAN",
    "IMAGENET_STD",
    "ModelError",
    "OnnxClassifier",
    "check_rgb",
    "load_classifier",
    "onnx_logits",
    "preprocess",
    "read_sidecar",
    "sidecar_path",
    "validate_sidecar",
    "write_sidecar",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        "DEFAULT_MODEL": "vinenav.cnn.runtime",
        "OnnxClassifier": "vinenav.cnn.runtime",
        "load_classifier": "vinenav.cnn.runtime",
        "onnx_logits": "vinenav.cnn.runtime",
        "IMAGENET_MEAN": "vinenav.cnn.preprocess",
        "IMAGENET_STD": "vinenav.cnn.preprocess",
        "check_rgb": "vinenav.cnn.preprocess",
        "preprocess": "vinenav.cnn.preprocess",
        "read_sidecar": "vinenav.cnn.sidecar",
        "sidecar_path": "vinenav.cnn.sidecar",
        "validate_sidecar": "vinenav.cnn.sidecar",
        "write_sidecar": "vinenav.cnn.sidecar",
        "ModelError": "vinenav.errors",
    },
)
