"""A tiny ONNX model for the pipeline and memory probes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

from vinenav.core.types import LABELS


@pytest.fixture
def confident_model(tmp_path: Path) -> Path:
    """Channel means x 10: a green (canopy) image says 'center' with high confidence."""
    path = tmp_path / "m.onnx"
    w = np.eye(3, dtype=np.float32) * 10.0
    graph = helper.make_graph(
        [
            helper.make_node("ReduceMean", ["input"], ["m"], axes=[2, 3], keepdims=0),
            helper.make_node("MatMul", ["m", "W"], ["logits"]),
        ],
        "confident",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, 16, 16])],
        [helper.make_tensor_value_info("logits", TensorProto.FLOAT, [1, 3])],
        [helper.make_tensor("W", TensorProto.FLOAT, (3, 3), w.flatten().tolist())],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, str(path))
    side = {"labels": list(LABELS), "input_size": [16, 16], "mean": [0, 0, 0], "std": [1, 1, 1]}
    path.with_suffix(".json").write_text(json.dumps(side), encoding="utf-8")
    return path
