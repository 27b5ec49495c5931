"""The model sidecar: validation, defaults, round trip through JSON."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.cnn.sidecar import (
    ModelError,
    read_sidecar,
    sidecar_path,
    validate_sidecar,
    write_sidecar,
)

MINIMAL = {
    "labels": ["left", "center", "right"],
    "input_size": [224, 224],
    "mean": [0.485, 0.456, 0.406],
    "std": [0.229, 0.224, 0.225],
}


def test_sidecar_path_is_next_to_the_model() -> None:
    assert sidecar_path("/m/dir/net_int8.onnx") == Path("/m/dir/net_int8.json")


def test_defaults_are_filled_in() -> None:
    side = validate_sidecar(MINIMAL)
    assert side["precision"] == "fp32"
    assert side["pruned_ratio"] == 0.0
    assert side["output"] == "logits"
    assert side["arch"] == "unknown"
    assert side["parity"] == {}
    assert side["training"] == {}
    assert side["data_hash"] == ""


def test_write_read_round_trip_with_numpy_values(tmp_path: Path) -> None:
    data = {
        **MINIMAL,
        "precision": "int8",
        "pruned_ratio": 0.3,
        "parity": {"max_abs_diff": np.float32(0.5), "class_agreement": np.float64(0.75)},
        "training": {"data": tmp_path / "synth", "input_size": (224, 224)},
    }
    path = write_sidecar(tmp_path / "m.onnx", data)
    assert path == tmp_path / "m.json"
    raw = json.loads(path.read_text())
    assert raw["parity"] == {"max_abs_diff": 0.5, "class_agreement": 0.75}
    assert raw["training"] == {"data": str(tmp_path / "synth"), "input_size": [224, 224]}
    back = read_sidecar(tmp_path / "m.onnx")
    assert back["precision"] == "int8"
    assert back["pruned_ratio"] == 0.3


def test_unstorable_value_is_refused(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match="cannot store object in a sidecar"):
        write_sidecar(tmp_path / "m.onnx", {**MINIMAL, "training": {"x": object()}})


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ([1, 2], r"m\.json: sidecar must be a JSON object, got list"),
        ({**MINIMAL, "output": "scores"}, r"'output' must be one of logits, probabilities"),
        ({**MINIMAL, "mean": [0.5, "x", 0.5]}, r"'mean' must be a list of 3 numbers"),
        ({**MINIMAL, "std": [0.5, float("nan"), 0.5]}, r"'std' must be a list of 3 numbers"),
        ({**MINIMAL, "input_size": [224.0, 224]}, r"'input_size' must be \[height, width\]"),
        ({**MINIMAL, "pruned_ratio": True}, r"'pruned_ratio' must be a number in \[0, 1\)"),
    ],
)
def test_validation_errors_name_the_file(data: object, message: str) -> None:
    with pytest.raises(ModelError, match=message):
        validate_sidecar(data, "m.json")


finite = st.floats(min_value=-10, max_value=10, allow_nan=False)
positive = st.floats(min_value=1e-3, max_value=10, allow_nan=False)


@settings(max_examples=30, deadline=None)
@given(
    mean=st.lists(finite, min_size=3, max_size=3),
    std=st.lists(positive, min_size=3, max_size=3),
    h=st.integers(1, 4096),
    w=st.integers(1, 4096),
)
def test_round_trip_is_exact(
    tmp_path_factory: pytest.TempPathFactory, mean: list[float], std: list[float], h: int, w: int
) -> None:
    path = tmp_path_factory.mktemp("s") / "m.onnx"
    write_sidecar(path, {**MINIMAL, "mean": mean, "std": std, "input_size": [h, w]})
    back = read_sidecar(path)
    assert back["mean"] == mean
    assert back["std"] == std
    assert back["input_size"] == [h, w]
