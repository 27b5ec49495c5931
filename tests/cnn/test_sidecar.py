"""The model sidecar: validation, defaults, round trip through JSON."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.cnn.runtime import DEFAULT_MODEL
from vinenav.cnn.sidecar import (
    ModelError,
    Parity,
    Sidecar,
    file_sha256,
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
    assert isinstance(side, Sidecar)
    assert (side.precision, side.pruned_ratio, side.output) == ("fp32", 0.0, "logits")
    assert (side.arch, side.data_hash, side.opset, side.mirror_average) == ("unknown", "", 0, False)
    assert (side.parity, side.quantization) == (None, None)
    assert dict(side.training) == {} and dict(side.metrics) == {}
    assert side.input_size == (224, 224) and side.mean == (0.485, 0.456, 0.406)


def test_the_bundled_sidecar_round_trips_exactly() -> None:
    raw = json.loads(DEFAULT_MODEL.with_suffix(".json").read_text())
    side = read_sidecar(DEFAULT_MODEL)
    assert side.to_json() == raw
    assert side.parity == Parity("onnx fp32", 0.8595638275146484, 1.0, 64)
    assert side.quantization is not None
    assert (side.quantization.format, side.quantization.calibration_images) == ("QDQ", 100)
    # Everything from the pooling on is float: the head, the mirror average, classes, bearing.
    kept = side.quantization.kept_fp32
    assert kept[:4] == (
        "/model/trunk/global_pool/flatten/Flatten",
        "/model/head/head.0/Gemm",
        "/model/head/head.1/Relu",
        "/model/head/head.3/Gemm",
    )
    assert {"/model/Add", "/Softmax", "/ReduceSum", "/Concat"} <= set(kept)
    assert (side.precision, side.opset, side.mirror_average) == ("int8", 17, True)
    assert side.bearing_output == "row_bearing_rad"
    assert side.temperature == raw["temperature"] and 1.0 < side.temperature < 3.0
    assert side.training["freeze_blocks"] == 4 and side.training["heading"] is True


def test_records_are_read_only() -> None:
    side = validate_sidecar({**MINIMAL, "training": {"epochs": 6}})
    with pytest.raises(TypeError):
        side.training["epochs"] = 7  # type: ignore[index]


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
    # The parity record is closed: its unset numbers are filled in, its unset options left out.
    assert raw["parity"] == {"reference": "", "max_abs_diff": 0.5, "class_agreement": 0.75, "n": 0}
    assert raw["training"] == {"data": str(tmp_path / "synth"), "input_size": [224, 224]}
    back = read_sidecar(tmp_path / "m.onnx")
    assert back.precision == "int8"
    assert back.pruned_ratio == 0.3
    assert back.parity == Parity(max_abs_diff=0.5, class_agreement=0.75)


def test_write_records_the_model_files_sha256(tmp_path: Path) -> None:
    model = tmp_path / "m.onnx"
    model.write_bytes(b"graph bytes")
    stale = "0" * 64  # e.g. the fp32 source's, in a quantised copy's sidecar
    write_sidecar(model, {**MINIMAL, "sha256": stale})
    # printf 'graph bytes' | sha256sum
    expected = "26d0900dac51fc6d16dfda2b932b2eeb10c2b3c1517d6e6365e224d05c23fcc3"
    assert read_sidecar(model).sha256 == expected == file_sha256(model)
    assert json.loads((tmp_path / "m.json").read_text())["sha256"] == expected
    # No model file yet: nothing to hash, the key is left out.
    write_sidecar(tmp_path / "later.onnx", MINIMAL)
    assert "sha256" not in json.loads((tmp_path / "later.json").read_text())


def test_the_bundled_sidecar_holds_the_bundled_models_sha256() -> None:
    assert read_sidecar(DEFAULT_MODEL).sha256 == file_sha256(DEFAULT_MODEL)


def test_unstorable_value_is_refused(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match="cannot store object in a sidecar"):
        write_sidecar(tmp_path / "m.onnx", {**MINIMAL, "training": {"x": object()}})


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ([1, 2], r"m\.json: sidecar must be a JSON object, got list"),
        ({**MINIMAL, "output": "scores"}, r"output: 'scores' is not one of 'logits', 'probab"),
        ({**MINIMAL, "mean": [0.5, "x", 0.5]}, r"mean\[1\]: expected a number, got 'x'"),
        ({**MINIMAL, "std": [0.5, float("nan"), 0.5]}, r"std\[1\]: nan is not a number"),
        ({**MINIMAL, "std": [0.5, float("inf"), 0.5]}, r"std\[1\]: inf is not finite"),
        ({**MINIMAL, "input_size": [224.0, 224]}, r"input_size\[0\]: expected an integer"),
        ({**MINIMAL, "pruned_ratio": True}, r"pruned_ratio: expected a number, got True"),
        ({**MINIMAL, "parity": {"max_abs": 1.0}}, r"parity\.max_abs: unknown key"),
        ({**MINIMAL, "training": [1]}, r"training: expected a mapping with string keys"),
        # Insane statistics (reliability review, finding 8): they loaded and drove on garbage.
        (
            {**MINIMAL, "std": [1e-30] * 3},
            r"std: \[1e-30, 1e-30, 1e-30\] must each lie in \[0.001, 10\] \(the 0-1 pixel scale",
        ),
        (
            {**MINIMAL, "mean": [1e30, 0, 0]},
            r"mean: \[1e\+30, 0.0, 0.0\] must each lie in \[0, 1\]",
        ),
        ({**MINIMAL, "mean": [123.675, 116.28, 103.53]}, r"mean: \[123.675, .*\] must each lie in"),
        ({**MINIMAL, "std": [58.395, 57.12, 57.375]}, r"std: \[58.395, .*\] must each lie in"),
        (
            {**MINIMAL, "input_size": [2000, 2000]},
            r"input_size: \[2000, 2000\]: each side must be at most 1024 pixels",
        ),
        (
            {**MINIMAL, "sha256": "abc"},
            r"sha256: 'abc' is not a sha256 \(64 lowercase hex digits\)",
        ),
    ],
)
def test_validation_errors_name_the_file(data: object, message: str) -> None:
    with pytest.raises(ModelError, match=message):
        validate_sidecar(data, "m.json")


finite = st.floats(min_value=0.0, max_value=1.0, allow_nan=False)  # the 0-1 pixel scale
positive = st.floats(min_value=1e-3, max_value=10, allow_nan=False)


@settings(max_examples=30, deadline=None)
@given(
    mean=st.lists(finite, min_size=3, max_size=3),
    std=st.lists(positive, min_size=3, max_size=3),
    h=st.integers(1, 1024),
    w=st.integers(1, 1024),
)
def test_round_trip_is_exact(
    tmp_path_factory: pytest.TempPathFactory, mean: list[float], std: list[float], h: int, w: int
) -> None:
    path = tmp_path_factory.mktemp("s") / "m.onnx"
    write_sidecar(path, {**MINIMAL, "mean": mean, "std": std, "input_size": [h, w]})
    back = read_sidecar(path)
    assert back.mean == tuple(mean)
    assert back.std == tuple(std)
    assert back.input_size == (h, w)
