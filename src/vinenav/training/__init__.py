"""The training workbench (torch/timm): models, data, training, export, quantisation,
pruning. Nothing here is imported until a name is used."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vinenav._lazy import attach

if TYPE_CHECKING:
    from vinenav.errors import ExportError, PruneError, QuantizeError, TrainingError, WeightsError
    from vinenav.training.evaluate import load_predictor
    from vinenav.training.export import export_checkpoint, export_onnx
    from vinenav.training.models import (
        Checkpoint,
        VineNet,
        build_model,
        load_checkpoint,
        save_checkpoint,
    )
    from vinenav.training.prune import prune_channels
    from vinenav.training.quantize import convert_fp16, quantize_int8
    from vinenav.training.train import TrainConfig, load_train_config, train

__all__ = [
    "Checkpoint",
    "ExportError",
    "PruneError",
    "QuantizeError",
    "TrainConfig",
    "TrainingError",
    "VineNet",
    "WeightsError",
    "build_model",
    "convert_fp16",
    "export_checkpoint",
    "export_onnx",
    "load_checkpoint",
    "load_predictor",
    "load_train_config",
    "prune_channels",
    "quantize_int8",
    "save_checkpoint",
    "train",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        "TrainConfig": "vinenav.training.train",
        "load_train_config": "vinenav.training.train",
        "train": "vinenav.training.train",
        "Checkpoint": "vinenav.training.models",
        "VineNet": "vinenav.training.models",
        "build_model": "vinenav.training.models",
        "load_checkpoint": "vinenav.training.models",
        "save_checkpoint": "vinenav.training.models",
        "export_checkpoint": "vinenav.training.export",
        "export_onnx": "vinenav.training.export",
        "convert_fp16": "vinenav.training.quantize",
        "quantize_int8": "vinenav.training.quantize",
        "prune_channels": "vinenav.training.prune",
        "load_predictor": "vinenav.training.evaluate",
        "ExportError": "vinenav.errors",
        "PruneError": "vinenav.errors",
        "QuantizeError": "vinenav.errors",
        "TrainingError": "vinenav.errors",
        "WeightsError": "vinenav.errors",
    },
)
