"""PyTorch -> ONNX export with a parity check against ONNX Runtime.

The exported graph takes N x 3 x H x W float32 (N dynamic) and returns N x 3 logits;
the sidecar next to it carries preprocessing, provenance and the measured parity.
"""

from __future__ import annotations

import io
import warnings
from collections.abc import Mapping
from contextlib import redirect_stdout
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from vinenav.classifier.preprocess import IMAGENET_MEAN, IMAGENET_STD
from vinenav.classifier.runtime import onnx_logits
from vinenav.classifier.sidecar import read_sidecar, write_sidecar
from vinenav.core.types import LABELS

DEFAULT_OPSET = 17
#: fp32 ONNX Runtime vs torch: both are float32 CPU kernels, so only summation order differs.
FP32_TOLERANCE = 1e-4
INPUT_NAME = "input"
OUTPUT_NAME = "logits"


class ExportError(ValueError):
    """Export failed or the exported graph does not reproduce the torch model."""


def random_inputs(input_size: tuple[int, int], n: int = 4, seed: int = 0) -> np.ndarray:
    """Standard-normal N x 3 x H x W inputs: the range of normalised images."""
    rng = np.random.default_rng(seed)
    return rng.standard_normal((n, 3, int(input_size[0]), int(input_size[1]))).astype(np.float32)


def torch_logits(model: nn.Module, x: np.ndarray) -> np.ndarray:
    """The model's outputs for a preprocessed batch (eval mode, no grad)."""
    model.eval()
    with torch.inference_mode():
        return model(torch.from_numpy(np.ascontiguousarray(x))).float().numpy()


def compare_logits(reference: np.ndarray, other: np.ndarray) -> dict[str, float]:
    """Maximum absolute difference and the share of samples with the same top class."""
    if reference.shape != other.shape:
        raise ExportError(f"output shapes differ: {reference.shape} vs {other.shape}")
    diff = float(np.max(np.abs(reference.astype(np.float64) - other.astype(np.float64))))
    agree = float(np.mean(reference.argmax(axis=1) == other.argmax(axis=1)))
    return {"max_abs_diff": diff, "class_agreement": agree, "n": int(reference.shape[0])}


def export_onnx(
    model: nn.Module,
    out_path: str | Path,
    input_size: tuple[int, int],
    sidecar: Mapping[str, Any],
    opset: int = DEFAULT_OPSET,
    parity_inputs: np.ndarray | None = None,
    tolerance: float = FP32_TOLERANCE,
) -> dict[str, Any]:
    """Export ``model`` to ``out_path`` (fp32), check it against torch, write the sidecar.

    ``sidecar`` supplies arch, mean, std, training, data_hash...; labels, input_size,
    precision and parity are set here. Returns the sidecar as written. Raises
    :class:`ExportError` (and leaves no model behind) when the max abs logit difference
    exceeds ``tolerance``.
    """
    out_path = Path(out_path)
    if out_path.suffix != ".onnx":
        raise ExportError(f"{out_path}: the output must be an .onnx file")
    h, w = int(input_size[0]), int(input_size[1])
    if h < 1 or w < 1:
        raise ExportError(f"input size must be positive, got {h}x{w}")
    out_path.parent.mkdir(parents=True, exist_ok=True)
    model = model.cpu().eval()
    dummy = torch.zeros(1, 3, h, w)
    with warnings.catch_warnings(), redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        # The TorchScript exporter writes one self-contained file (no external data)
        # whose ops every ONNX Runtime quantiser and provider knows.
        torch.onnx.export(
            model,
            (dummy,),
            str(out_path),
            input_names=[INPUT_NAME],
            output_names=[OUTPUT_NAME],
            dynamic_axes={INPUT_NAME: {0: "N"}, OUTPUT_NAME: {0: "N"}},
            opset_version=opset,
            do_constant_folding=True,
            dynamo=False,
        )
    x = random_inputs((h, w)) if parity_inputs is None else parity_inputs.astype(np.float32)
    if x.ndim != 4 or x.shape[1:] != (3, h, w):
        raise ExportError(f"parity inputs must be N x 3 x {h} x {w}, got {x.shape}")
    parity = compare_logits(torch_logits(model, x), onnx_logits(out_path, x))
    if not parity["max_abs_diff"] <= tolerance:
        out_path.unlink(missing_ok=True)
        raise ExportError(
            f"{out_path}: ONNX Runtime logits differ from torch by "
            f"{parity['max_abs_diff']:.3g} (> {tolerance:g}); export removed"
        )
    data: dict[str, Any] = {
        "mean": list(IMAGENET_MEAN),
        "std": list(IMAGENET_STD),
        "pruned_ratio": 0.0,
        **dict(sidecar),
        "labels": list(LABELS),
        "input_size": [h, w],
        "precision": "fp32",
        "parity": {**parity, "reference": "torch fp32", "tolerance": tolerance},
        "opset": opset,
    }
    write_sidecar(out_path, data)
    return read_sidecar(out_path)
