"""Pieces of the cnn/pipeline benchmark sections that are not timings."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper

from vinenav.bench.cnn import runtime_memory, time_ms, worst_case_frames
from vinenav.cnn.runtime import OnnxClassifier
from vinenav.core.planner import Planner
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import LABELS


def confident_model(path: Path) -> Path:
    """Channel means x 10: a green (canopy) image says 'center' with high confidence."""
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


def test_time_ms_calls_warmup_plus_repeats() -> None:
    calls: list[int] = []
    out = time_ms(lambda: calls.append(1), repeats=7, warmup=3)
    assert len(calls) == 10
    assert out["repeats"] == 7
    assert set(out) == {"median_ms", "p99_ms", "mean_ms", "cpu_median_ms", "repeats"}


def test_worst_case_frame_falls_back_to_the_cnn(tmp_path: Path) -> None:
    planner = Planner(VinenavConfig(), OnnxClassifier(confident_model(tmp_path / "m.onnx")))
    depth, rgb, reason = worst_case_frames(planner)
    assert depth.shape == (480, 640) and depth.dtype == np.uint16
    assert rgb.shape == (480, 640, 3) and rgb.dtype == np.uint8
    cmd = planner.step(depth, rgb)
    assert cmd.probabilities is not None  # the classifier decided
    assert "cnn" in reason and "cnn" in cmd.reason


def test_runtime_memory_probe_is_torch_free(tmp_path: Path) -> None:
    mem = runtime_memory(confident_model(tmp_path / "m.onnx"), frames=5)
    assert mem["torch_imported"] is False
    assert mem["frames"] == 5
    assert 10.0 < mem["vmrss_mb"] <= mem["peak_rss_mb"]
