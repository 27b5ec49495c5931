"""OnnxClassifier / load_classifier on tiny hand-built ONNX graphs (no torch needed).

The graph averages each input channel over the image and multiplies by a 3 x K matrix,
so for a uniform frame the logits are known by hand from the sidecar's mean/std.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from onnx import TensorProto, helper

from vinenav.cnn.preprocess import preprocess, resize_rgb
from vinenav.cnn.runtime import (
    DEFAULT_MODEL,
    ModelError,
    OnnxClassifier,
    load_classifier,
    probe_frame,
    resolve_providers,
)
from vinenav.cnn.sidecar import write_sidecar
from vinenav.core.types import LABELS, Classifier


def channel_mean_model(
    path: Path,
    size_hw: tuple[int, int] | None = (8, 8),
    n_classes: int = 3,
    weight: np.ndarray | None = None,
    softmax: bool = False,
    sqrt_of_negated: bool = False,
) -> Path:
    """ONNX graph: logits = mean_hw(x) @ weight (identity by default); ``softmax`` ends it with
    a Softmax (a probabilities graph); ``sqrt_of_negated`` takes sqrt(-mean) first (finite on
    zeros, NaN on any brighter-than-mean frame)."""
    w = np.eye(3, n_classes, dtype=np.float32) if weight is None else weight.astype(np.float32)
    h, wd = size_hw if size_hw is not None else ("H", "W")
    nodes = [helper.make_node("ReduceMean", ["input"], ["m"], axes=[2, 3], keepdims=0)]
    if sqrt_of_negated:
        nodes += [helper.make_node("Neg", ["m"], ["neg"]), helper.make_node("Sqrt", ["neg"], ["r"])]
    last = "z" if softmax else "logits"
    nodes.append(helper.make_node("MatMul", ["r" if sqrt_of_negated else "m", "W"], [last]))
    if softmax:
        nodes.append(helper.make_node("Softmax", ["z"], ["logits"], axis=1))
    graph = helper.make_graph(
        nodes,
        "channel_mean",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, ["N", 3, h, wd])],
        [helper.make_tensor_value_info("logits", TensorProto.FLOAT, ["N", n_classes])],
        [helper.make_tensor("W", TensorProto.FLOAT, w.shape, w.flatten().tolist())],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return path


def write_json(path: Path, data: object) -> None:
    path.write_text(json.dumps(data), encoding="utf-8")


def sidecar(**overrides: object) -> dict[str, object]:
    base: dict[str, object] = {
        "labels": list(LABELS),
        "input_size": [8, 8],
        "mean": [0.5, 0.25, 0.0],
        "std": [0.5, 0.25, 1.0],
        "arch": "channel_mean",
        "precision": "fp32",
        "pruned_ratio": 0.0,
    }
    base.update(overrides)
    return base


@pytest.fixture
def model(tmp_path: Path) -> Path:
    path = channel_mean_model(tmp_path / "m.onnx")
    write_json(tmp_path / "m.json", sidecar())
    return path


def test_sidecar_drives_preprocessing(model: Path) -> None:
    clf = OnnxClassifier(model)
    white = np.full((16, 20, 3), 255, np.uint8)
    # (1 - mean) / std per channel: (1-0.5)/0.5, (1-0.25)/0.25, (1-0)/1
    np.testing.assert_allclose(clf.logits(white), [1.0, 3.0, 1.0], atol=1e-6)
    # softmax([1, 3, 1]) = e / (2e + e^3), e^3 / (2e + e^3)
    np.testing.assert_allclose(clf.predict(white), [0.106507, 0.786986, 0.106507], atol=1e-5)
    assert clf.predict(white).dtype == np.float32


def test_other_mean_std_gives_matching_input(tmp_path: Path) -> None:
    channel_mean_model(tmp_path / "a.onnx")
    write_json(tmp_path / "a.json", sidecar(mean=[0.0, 0.0, 0.0], std=[1.0, 1.0, 1.0]))
    channel_mean_model(tmp_path / "b.onnx")
    write_json(tmp_path / "b.json", sidecar(mean=[0.2, 0.4, 0.6], std=[0.1, 0.2, 0.4]))
    grey = np.full((8, 8, 3), 51, np.uint8)  # 51 / 255 = 0.2
    a = OnnxClassifier(tmp_path / "a.onnx")
    b = OnnxClassifier(tmp_path / "b.onnx")
    np.testing.assert_allclose(a.logits(grey), [0.2, 0.2, 0.2], atol=1e-6)
    # (0.2-0.2)/0.1, (0.2-0.4)/0.2, (0.2-0.6)/0.4
    np.testing.assert_allclose(b.logits(grey), [0.0, -1.0, -1.0], atol=1e-6)
    assert b.preprocess(grey).shape == (1, 3, 8, 8)


def test_implements_classifier_protocol(model: Path) -> None:
    clf = OnnxClassifier(model)
    assert isinstance(clf, Classifier)
    assert clf.labels == ("left", "center", "right")
    assert clf.input_size == (8, 8)
    assert clf.precision == "fp32"
    assert clf.providers == ["CPUExecutionProvider"]


def test_predict_batch_and_class_order(tmp_path: Path) -> None:
    # Only the red channel feeds "right" (column 2); blue feeds "left".
    w = np.array([[0, 0, 5], [0, 0, 0], [5, 0, 0]], np.float32)
    channel_mean_model(tmp_path / "m.onnx", weight=w)
    write_json(tmp_path / "m.json", sidecar(mean=[0, 0, 0], std=[1, 1, 1]))
    clf = OnnxClassifier(tmp_path / "m.onnx")
    red = np.zeros((8, 8, 3), np.uint8)
    red[..., 0] = 255
    blue = np.zeros((8, 8, 3), np.uint8)
    blue[..., 2] = 255
    probs = clf.predict_batch([red, blue])
    assert probs.shape == (2, 3)
    assert [LABELS[i] for i in probs.argmax(axis=1)] == ["right", "left"]
    np.testing.assert_allclose(probs.sum(axis=1), [1.0, 1.0], atol=1e-6)


def test_probability_output_is_not_softmaxed_twice(tmp_path: Path) -> None:
    w = np.diag([1.0, 3.0, 1.0]).astype(np.float32)
    channel_mean_model(tmp_path / "m.onnx", weight=w, softmax=True)
    write_json(tmp_path / "m.json", sidecar(mean=[0, 0, 0], std=[1, 1, 1], output="probabilities"))
    clf = OnnxClassifier(tmp_path / "m.onnx")
    # The graph's softmax([1, 3, 1]) as it is (a second softmax would give [0.30, 0.40, 0.30]).
    white = np.full((8, 8, 3), 255, np.uint8)
    np.testing.assert_allclose(clf.predict(white), [0.106507, 0.786986, 0.106507], atol=1e-5)


# -- the sidecar checked against the graph (reliability review, finding 8) ----------------


def test_probabilities_on_a_logits_graph_are_refused(tmp_path: Path) -> None:
    # It loaded before: the logits were taken as probabilities and the confidence gate meant
    # nothing. On the probe frame this graph gives its channel means, which do not sum to 1.
    channel_mean_model(tmp_path / "m.onnx")
    write_json(tmp_path / "m.json", sidecar(mean=[0, 0, 0], std=[1, 1, 1], output="probabilities"))
    with pytest.raises(
        ModelError,
        match=r"m\.onnx \(sidecar m\.json\): output 'probabilities', but on a test frame the "
        r"graph gives \[.*\] \(sum .*\), not probabilities: is it 'logits'\?",
    ):
        OnnxClassifier(tmp_path / "m.onnx")


def test_logits_from_a_softmax_graph_are_refused(tmp_path: Path) -> None:
    channel_mean_model(tmp_path / "m.onnx", softmax=True)
    write_json(tmp_path / "m.json", sidecar())
    with pytest.raises(
        ModelError, match=r"output 'logits', but .* which sum to 1: set output to 'probabilities'"
    ):
        OnnxClassifier(tmp_path / "m.onnx")


def test_the_start_up_check_runs_a_real_frame_through_preprocessing(tmp_path: Path) -> None:
    # sqrt(-mean) is 0 on the old zero tensor, so this graph loaded and failed on every frame.
    channel_mean_model(tmp_path / "m.onnx", sqrt_of_negated=True)
    write_json(tmp_path / "m.json", sidecar(mean=[0, 0, 0], std=[1, 1, 1]))
    with pytest.raises(ModelError, match=r"m\.onnx: the graph outputs non-finite values"):
        OnnxClassifier(tmp_path / "m.onnx")
    frame = probe_frame()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert 60 < frame.mean() < 200 and frame.std() > 20  # sky, ground, canopy: not flat grey


def copy_default(tmp_path: Path, cut_bytes: int = 0) -> Path:
    data = DEFAULT_MODEL.read_bytes()
    dst = tmp_path / "copy.onnx"
    dst.write_bytes(data[: len(data) - cut_bytes])
    (tmp_path / "copy.json").write_bytes(DEFAULT_MODEL.with_suffix(".json").read_bytes())
    return dst


def test_a_model_that_does_not_match_its_sidecars_sha256_is_refused(tmp_path: Path) -> None:
    # Cutting the last 100 bytes only lost metadata: the copy loaded with identical output.
    path = copy_default(tmp_path, cut_bytes=100)
    recorded = json.loads(DEFAULT_MODEL.with_suffix(".json").read_text())["sha256"]
    with pytest.raises(
        ModelError,
        match=rf"copy\.onnx: sha256 [0-9a-f]{{16}}\.\.\. does not match {recorded[:16]}\.\.\. in "
        r"sidecar copy\.json: the model file was changed or damaged after export",
    ):
        OnnxClassifier(path)
    assert OnnxClassifier(copy_default(tmp_path)).sidecar.sha256 == recorded


def test_a_sidecar_without_sha256_loads_with_a_warning(
    model: Path, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level("WARNING", logger="vinenav.cnn.runtime"):
        OnnxClassifier(model)
    assert f"{model}: sidecar m.json records no sha256" in caplog.text


def test_an_exported_sidecar_is_checked(tmp_path: Path) -> None:
    path = channel_mean_model(tmp_path / "m.onnx")
    write_sidecar(path, sidecar())  # records the sha256 of m.onnx
    OnnxClassifier(path)
    channel_mean_model(path, weight=2 * np.eye(3, dtype=np.float32))  # replaced after export
    with pytest.raises(ModelError, match=r"m\.onnx: sha256 .* does not match"):
        OnnxClassifier(path)


def test_dynamic_spatial_graph_accepts_sidecar_size(tmp_path: Path) -> None:
    channel_mean_model(tmp_path / "m.onnx", size_hw=None)
    write_json(tmp_path / "m.json", sidecar(input_size=[12, 10]))
    clf = OnnxClassifier(tmp_path / "m.onnx")
    assert clf.preprocess(np.zeros((30, 40, 3), np.uint8)).shape == (1, 3, 12, 10)


def test_bad_rgb_is_a_value_error(model: Path) -> None:
    clf = OnnxClassifier(model)
    with pytest.raises(ValueError, match="must be uint8"):
        clf.predict(np.zeros((8, 8, 3), np.float32))
    with pytest.raises(ValueError, match=r"H x W x 3"):
        clf.predict(np.zeros((8, 8), np.uint8))


# -- bad model files ------------------------------------------------------------


def test_missing_model_file(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match=r"nope\.onnx: model file not found"):
        OnnxClassifier(tmp_path / "nope.onnx")


def test_corrupt_model_file(tmp_path: Path) -> None:
    (tmp_path / "bad.onnx").write_bytes(b"\x08\x07 this is not a protobuf \xff\xfe")
    write_json(tmp_path / "bad.json", sidecar())
    with pytest.raises(ModelError, match=r"bad\.onnx: not a loadable ONNX model"):
        OnnxClassifier(tmp_path / "bad.onnx")


def test_missing_sidecar(tmp_path: Path) -> None:
    channel_mean_model(tmp_path / "m.onnx")
    with pytest.raises(ModelError, match=r"m\.json: sidecar not found"):
        OnnxClassifier(tmp_path / "m.onnx")


def test_sidecar_not_json(tmp_path: Path) -> None:
    channel_mean_model(tmp_path / "m.onnx")
    (tmp_path / "m.json").write_text("{labels: oops", encoding="utf-8")
    with pytest.raises(ModelError, match=r"m\.json: sidecar is not valid JSON"):
        OnnxClassifier(tmp_path / "m.onnx")


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (
            {"labels": ["right", "center", "left"]},
            r"labels: must be \['left', 'center', 'right'\], got \['right', 'center', 'left'\]",
        ),
        ({"input_size": [224]}, r"input_size: expected 2 values, got 1"),
        ({"input_size": [0, 8]}, r"input_size: \[0, 8\] must be positive"),
        ({"mean": [0.5, 0.5]}, r"mean: expected 3 values, got 2"),
        ({"std": [0.5, 0.0, 0.5]}, r"std: \[0.5, 0.0, 0.5\] must be positive"),
        ({"precision": "int4"}, r"precision: 'int4' is not one of 'fp32', 'fp16', 'int8'"),
        ({"pruned_ratio": 1.5}, r"pruned_ratio: 1.5 must be less than 1.0"),
        ({"temperature": 0.0}, r"temperature: 0.0 must be greater than 0.0"),
        ({"colour": 0.5}, r"colour: unknown key \(known keys: arch, bearing_output, data_hash"),
        ({"std": [1e-30, 1e-30, 1e-30]}, r"std: \[1e-30, 1e-30, 1e-30\] must each lie in"),
        ({"mean": [1e30, 0.0, 0.0]}, r"mean: \[1e\+30, 0.0, 0.0\] must each lie in \[0, 1\]"),
    ],
)
def test_invalid_sidecar_values(tmp_path: Path, overrides: dict[str, object], message: str) -> None:
    channel_mean_model(tmp_path / "m.onnx")
    write_json(tmp_path / "m.json", sidecar(**overrides))
    with pytest.raises(ModelError, match=r"m\.json: " + message):
        OnnxClassifier(tmp_path / "m.onnx")


def test_sidecar_missing_keys(tmp_path: Path) -> None:
    channel_mean_model(tmp_path / "m.onnx")
    write_json(tmp_path / "m.json", {"labels": list(LABELS), "input_size": [8, 8]})
    with pytest.raises(ModelError, match=r"m\.json: sidecar lacks the key\(s\) mean, std"):
        OnnxClassifier(tmp_path / "m.onnx")


def test_sidecar_input_size_does_not_match_graph(tmp_path: Path) -> None:
    channel_mean_model(tmp_path / "m.onnx", size_hw=(8, 8))
    write_json(tmp_path / "m.json", sidecar(input_size=[224, 224]))
    with pytest.raises(
        ModelError,
        match=r"m\.onnx .*input size mismatch: the graph takes 8x8, the sidecar says 224x224",
    ):
        OnnxClassifier(tmp_path / "m.onnx")


def test_class_count_does_not_match_graph(tmp_path: Path) -> None:
    channel_mean_model(tmp_path / "m.onnx", n_classes=4)
    write_json(tmp_path / "m.json", sidecar())
    with pytest.raises(ModelError, match=r"m\.onnx .*graph outputs 4 classes, the sidecar has 3"):
        OnnxClassifier(tmp_path / "m.onnx")


def test_unavailable_provider_is_a_clear_error(model: Path) -> None:
    with pytest.raises(ModelError, match=r"'NoSuchExecutionProvider' is not available .*CPUEx"):
        OnnxClassifier(model, providers=("NoSuchExecutionProvider",))


def test_resolve_providers_aliases_and_fallback() -> None:
    avail = ["TensorrtExecutionProvider", "CUDAExecutionProvider", "CPUExecutionProvider"]
    assert resolve_providers(["tensorrt", "cuda"], avail) == [
        ("TensorrtExecutionProvider", {"trt_fp16_enable": True}),
        "CUDAExecutionProvider",
        "CPUExecutionProvider",
    ]
    assert resolve_providers(["cpu"], avail) == ["CPUExecutionProvider"]
    with pytest.raises(ModelError, match=r"'openvino' is not available"):
        resolve_providers(["openvino"], avail)
    with pytest.raises(ModelError, match="no execution provider given"):
        resolve_providers([], avail)


def test_the_tensorrt_engine_cache() -> None:
    avail = ["TensorrtExecutionProvider", "CPUExecutionProvider"]
    assert resolve_providers(["trt"], avail, "/var/cache/vinenav") == [
        (
            "TensorrtExecutionProvider",
            {
                "trt_fp16_enable": True,
                "trt_engine_cache_enable": True,
                "trt_engine_cache_path": "/var/cache/vinenav",
            },
        ),
        "CPUExecutionProvider",
    ]
    # the cache is TensorRT's: nothing changes for the others
    assert resolve_providers(["cpu"], avail, "/var/cache/vinenav") == ["CPUExecutionProvider"]


def test_threads_must_be_positive(model: Path) -> None:
    with pytest.raises(ModelError, match=r"m\.onnx: threads must be >= 1, got 0"):
        OnnxClassifier(model, threads=0)


# -- load_classifier ---------------------------------------------------------------


def test_load_classifier_none_and_path(model: Path) -> None:
    assert load_classifier("none") is None
    assert load_classifier("None") is None
    clf = load_classifier(str(model))
    assert isinstance(clf, OnnxClassifier)
    assert clf.path == model


def test_load_classifier_rejects_non_onnx(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match=r"model\.pt: expected an \.onnx model file"):
        load_classifier(tmp_path / "model.pt")


def test_load_classifier_default_is_the_bundled_model() -> None:
    assert DEFAULT_MODEL.parts[-3:] == ("assets", "models", "default.onnx")
    if DEFAULT_MODEL.is_file():
        clf = load_classifier("default")
        assert isinstance(clf, OnnxClassifier)
        assert clf.labels == LABELS
    else:
        with pytest.raises(ModelError, match="bundled default model is missing"):
            load_classifier("default")


@settings(max_examples=25, deadline=None)
@given(
    h=st.integers(1, 120),
    w=st.integers(1, 120),
    size=st.tuples(st.integers(4, 64), st.integers(4, 64)),
    mean=st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3),
    std=st.lists(st.floats(0.05, 2.0), min_size=3, max_size=3),
    seed=st.integers(0, 2**16),
)
def test_runtime_preprocess_is_the_documented_arithmetic(
    tmp_path_factory: pytest.TempPathFactory,
    h: int,
    w: int,
    size: tuple[int, int],
    mean: list[float],
    std: list[float],
    seed: int,
) -> None:
    tmp = tmp_path_factory.mktemp("pp")
    channel_mean_model(tmp / "m.onnx", size_hw=None)
    write_json(tmp / "m.json", sidecar(input_size=list(size), mean=mean, std=std))
    clf = OnnxClassifier(tmp / "m.onnx")
    rgb = np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)
    fast = clf.preprocess(rgb)
    np.testing.assert_array_equal(fast, preprocess(rgb, size, mean, std))  # the one path
    # (x / 255 - mean) / std after the shared resize, in numpy float64.
    x = resize_rgb(rgb, size).astype(np.float64) / 255.0
    ref = ((x - np.asarray(mean)) / np.asarray(std)).transpose(2, 0, 1)[None]
    assert fast.shape == ref.shape == (1, 3, *size)
    assert fast.dtype == np.float32 and fast.flags.c_contiguous
    np.testing.assert_allclose(fast, ref, atol=1e-5, rtol=0)


def bearing_model(path: Path, v: tuple[float, float, float] = (0.1, 0.0, 0.0)) -> Path:
    """channel_mean_model's logits plus a second output ``row_bearing_rad`` = mean_hw(x) @ v."""
    nodes = [
        helper.make_node("ReduceMean", ["input"], ["m"], axes=[2, 3], keepdims=0),
        helper.make_node("MatMul", ["m", "W"], ["logits"]),
        helper.make_node("MatMul", ["m", "V"], ["row_bearing_rad"]),
    ]
    graph = helper.make_graph(
        nodes,
        "bearing",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, ["N", 3, 8, 8])],
        [
            helper.make_tensor_value_info("logits", TensorProto.FLOAT, ["N", 3]),
            helper.make_tensor_value_info("row_bearing_rad", TensorProto.FLOAT, ["N", 1]),
        ],
        [
            helper.make_tensor("W", TensorProto.FLOAT, [3, 3], np.eye(3).flatten().tolist()),
            helper.make_tensor("V", TensorProto.FLOAT, [3, 1], list(v)),
        ],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return path


WHITE = np.full((8, 8, 3), 255, np.uint8)  # normalised (1 - mean) / std = (1, 3, 1)


def test_the_sidecar_temperature_divides_the_logits(tmp_path: Path) -> None:
    path = channel_mean_model(tmp_path / "m.onnx")
    write_json(tmp_path / "m.json", sidecar(temperature=2.0))
    clf = OnnxClassifier(path)
    np.testing.assert_allclose(clf.logits(WHITE), [1.0, 3.0, 1.0], atol=1e-5)
    e = np.exp([0.5, 1.5, 0.5])
    np.testing.assert_allclose(clf.predict(WHITE), e / e.sum(), atol=1e-5)
    pred = clf.infer(WHITE)
    assert pred.bearing_rad is None and not clf.has_heading
    assert pred.confidence == pytest.approx(e[1] / e.sum(), abs=1e-5)


def test_a_heading_output_gives_the_bearing(tmp_path: Path) -> None:
    path = bearing_model(tmp_path / "m.onnx")
    write_json(tmp_path / "m.json", sidecar(bearing_output="row_bearing_rad"))
    clf = OnnxClassifier(path)
    assert clf.has_heading
    pred = clf.infer(WHITE)
    assert pred.bearing_rad == pytest.approx(0.1, abs=1e-6)  # 0.1 x 1
    e = np.exp([1.0, 3.0, 1.0])
    np.testing.assert_allclose(pred.probabilities, e / e.sum(), atol=1e-5)
    np.testing.assert_allclose(clf.predict(WHITE), e / e.sum(), atol=1e-5)
    # Without bearing_output in the sidecar (an old sidecar), the same graph loads class-only.
    write_json(tmp_path / "m.json", sidecar())
    assert OnnxClassifier(path).infer(WHITE).bearing_rad is None


def test_a_bearing_output_the_graph_lacks_is_refused(tmp_path: Path) -> None:
    path = channel_mean_model(tmp_path / "m.onnx")
    write_json(tmp_path / "m.json", sidecar(bearing_output="heading"))
    with pytest.raises(
        ModelError,
        match=r"m\.onnx \(sidecar m\.json\): bearing_output 'heading' is not an output of the "
        r"graph \(outputs: logits\)",
    ):
        OnnxClassifier(path)
