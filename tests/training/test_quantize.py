"""FP16 and INT8 variants: class agreement with fp32, sidecars, calibration images."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import onnx
import pytest
import torch
from torch import nn

from vinenav.cnn.runtime import OnnxClassifier
from vinenav.cnn.sidecar import read_sidecar, write_sidecar
from vinenav.datasets.layout import Sample, write_manifest
from vinenav.training.export import export_onnx
from vinenav.training.quantize import (
    QuantizeError,
    agreement,
    convert_fp16,
    load_images,
    quantize_int8,
)

pytestmark = pytest.mark.train
torch.set_num_threads(1)
SIZE = (24, 24)
MEAN, STD = [0.5, 0.5, 0.5], [0.25, 0.25, 0.25]


def stripe_image(label: str, rng: np.random.Generator) -> np.ndarray:
    """A bright vertical stripe left / in the middle / right, on noise."""
    img = rng.integers(0, 60, (24, 24, 3), dtype=np.uint8)
    x0 = {"left": 0, "center": 8, "right": 16}[label]
    img[:, x0 : x0 + 8] = 220
    return img


def make_dataset(root: Path, per_class: int = 12) -> Path:
    rng = np.random.default_rng(0)
    samples = []
    for label in ("left", "center", "right"):
        (root / label).mkdir(parents=True)
        for i in range(per_class):
            rel = f"{label}/{i:03d}.png"
            cv2.imwrite(str(root / rel), cv2.cvtColor(stripe_image(label, rng), cv2.COLOR_RGB2BGR))
            split = "train" if i < per_class * 2 // 3 else "test"
            samples.append(Sample(path=rel, label=label, source="sim", split=split))
    write_manifest(root, samples)
    return root


def trained_model(data: Path) -> nn.Module:
    torch.manual_seed(0)
    model = nn.Sequential(
        nn.Conv2d(3, 8, 3, padding=1),
        nn.BatchNorm2d(8),
        nn.ReLU(),
        nn.AdaptiveAvgPool2d((1, 3)),
        nn.Flatten(),
        nn.Linear(24, 3),
    )
    x, y = load_images(data, "train", 100, SIZE, MEAN, STD)
    opt = torch.optim.Adam(model.parameters(), lr=0.05)
    xt, yt = torch.from_numpy(x), torch.from_numpy(y)
    model.train()
    for _ in range(60):
        opt.zero_grad()
        nn.functional.cross_entropy(model(xt), yt).backward()
        opt.step()
    return model.eval()


@pytest.fixture(scope="module")
def fp32(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("quant")
    data = make_dataset(root / "data")
    model = trained_model(data)
    export_onnx(model, root / "m.onnx", SIZE, {"arch": "tiny", "mean": MEAN, "std": STD})
    return root / "m.onnx", data


def test_load_images_reads_the_split_through_preprocess(tmp_path: Path) -> None:
    root = tmp_path / "d"
    (root / "left").mkdir(parents=True)
    (root / "right").mkdir()
    grey = np.full((10, 10, 3), 51, np.uint8)  # 51/255 = 0.2
    cv2.imwrite(str(root / "left/a.png"), grey)
    cv2.imwrite(str(root / "right/b.png"), grey)
    write_manifest(
        root,
        [
            Sample("left/a.png", "left", "sim", split="train"),
            Sample("right/b.png", "right", "sim", split="test"),
        ],
    )
    x, y = load_images(root, "train", 5, (4, 6), [0.2, 0.1, 0.0], [0.1, 0.1, 0.2])
    assert x.shape == (1, 3, 4, 6)
    assert y.tolist() == [0]
    # (0.2-0.2)/0.1, (0.2-0.1)/0.1, (0.2-0)/0.2
    np.testing.assert_allclose(x[0, :, 0, 0], [0.0, 1.0, 1.0], atol=1e-5)
    _, y = load_images(root, "test", 5, (4, 6), [0, 0, 0], [1, 1, 1])
    assert y.tolist() == [2]
    with pytest.raises(QuantizeError, match=r"d: no 'val' images in the manifest"):
        load_images(root, "val", 5, (4, 6), [0, 0, 0], [1, 1, 1])


def test_agreement_by_hand() -> None:
    a = np.array([[0.0, 1.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    b = np.array([[0.0, 1.5, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 1.0], [1.0, 0.0, 0.0]])
    assert agreement(a, b) == {"max_abs_diff": 2.0, "class_agreement": 0.75, "n": 4}


def test_int8_agrees_with_fp32(fp32: tuple[Path, Path], tmp_path: Path) -> None:
    src, data = fp32
    calib, _ = load_images(data, "train", 16, SIZE, MEAN, STD)
    test_x, test_y = load_images(data, "test", 100, SIZE, MEAN, STD)
    side = quantize_int8(src, tmp_path / "q.onnx", calib, test_x)
    assert side.precision == "int8"
    assert side.quantization is not None and side.parity is not None
    assert side.quantization.calibration_images == 16
    assert side.quantization.format == "QDQ"
    assert side.parity.n == 12 and side.parity.reference == "onnx fp32"
    assert side.parity.class_agreement >= 11 / 12
    assert list(side.mean) == MEAN and side.arch == "tiny"
    graph = onnx.load(str(tmp_path / "q.onnx")).graph
    ops = {n.op_type for n in graph.node}
    assert {"QuantizeLinear", "DequantizeLinear"} <= ops
    # The convolution is quantised, the fully connected layer (Gemm) stays float.
    assert len(side.quantization.kept_fp32) == 1
    gemm = next(n for n in graph.node if n.op_type == "Gemm")
    weight = next(t for t in graph.initializer if t.name == gemm.input[1])
    assert weight.data_type == onnx.TensorProto.FLOAT
    assert any(t.data_type == onnx.TensorProto.INT8 and len(t.dims) == 4 for t in graph.initializer)
    # The trained fp32 model separates the stripes; the INT8 one through the runtime too.
    clf = OnnxClassifier(tmp_path / "q.onnx")
    assert clf.precision == "int8"
    pred = clf.logits_from_tensor(test_x).argmax(axis=1)
    assert np.mean(pred == test_y) >= 11 / 12


def test_fp16_agrees_with_fp32(fp32: tuple[Path, Path], tmp_path: Path) -> None:
    src, data = fp32
    test_x, _ = load_images(data, "test", 100, SIZE, MEAN, STD)
    side = convert_fp16(src, tmp_path / "h.onnx", test_x)
    assert side.precision == "fp16" and side.parity is not None
    assert side.parity.class_agreement == 1.0
    assert side.parity.max_abs_diff < 0.05
    model = onnx.load(str(tmp_path / "h.onnx"))
    # fp32 in and out (drop-in), fp16 weights inside.
    assert model.graph.input[0].type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    assert model.graph.output[0].type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    assert any(t.data_type == onnx.TensorProto.FLOAT16 for t in model.graph.initializer)
    assert OnnxClassifier(tmp_path / "h.onnx").predict(np.zeros((24, 24, 3), np.uint8)).shape == (
        3,
    )


def test_quantize_errors(fp32: tuple[Path, Path], tmp_path: Path) -> None:
    src, _ = fp32
    x = np.zeros((1, 3, 24, 24), np.float32)
    with pytest.raises(QuantizeError, match=r"none\.onnx: model file not found"):
        quantize_int8(tmp_path / "none.onnx", tmp_path / "q.onnx", x, x)
    with pytest.raises(QuantizeError, match=r"calibration method 'magic' is not one of minmax"):
        quantize_int8(src, tmp_path / "q.onnx", x, x, method="magic")
    with pytest.raises(QuantizeError, match=r"calibration needs N x 3 x H x W images, got \(0,"):
        quantize_int8(src, tmp_path / "q.onnx", x[:0], x)
    # An fp16 model is not re-quantised.
    half = tmp_path / "half.onnx"
    half.write_bytes(src.read_bytes())
    write_sidecar(half, replace(read_sidecar(src), precision="fp16"))
    with pytest.raises(QuantizeError, match=r"half\.onnx: expected an fp32 model, .* says fp16"):
        convert_fp16(half, tmp_path / "h2.onnx", x)


class MirrorAveraged(nn.Module):
    """The tiny net as VineNet averages it: the frame and its mirror, left/right swapped."""

    def __init__(self, inner: nn.Module) -> None:
        super().__init__()
        self.inner = inner

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n = x.shape[0]
        both = self.inner(torch.cat([x, torch.flip(x, dims=[3])]))
        return (both[:n] + both[n:, [2, 1, 0]]) / 2


def test_int8_keeps_everything_after_the_head_float(tmp_path: Path) -> None:
    data = make_dataset(tmp_path / "data")
    model = MirrorAveraged(trained_model(data)).eval()
    src = tmp_path / "m.onnx"
    export_onnx(
        model, src, SIZE, {"arch": "tiny", "mean": MEAN, "std": STD, "mirror_average": True}
    )
    calib, _ = load_images(data, "train", 16, SIZE, MEAN, STD)
    test_x, _ = load_images(data, "test", 100, SIZE, MEAN, STD)
    side = quantize_int8(src, tmp_path / "q.onnx", calib, test_x)
    graph = onnx.load(str(tmp_path / "q.onnx")).graph
    gemm = next(n for n in graph.node if n.op_type == "Gemm")
    after = graph.node[list(graph.node).index(gemm) :]
    assert not [n.name for n in after if n.op_type in ("QuantizeLinear", "DequantizeLinear")]
    assert side.quantization is not None
    assert gemm.name in side.quantization.kept_fp32
    assert any(n.op_type == "Add" and n.name in side.quantization.kept_fp32 for n in graph.node)
    # Exactly symmetric: a mirrored frame gives the mirrored logits.
    clf = OnnxClassifier(tmp_path / "q.onnx")
    rng = np.random.default_rng(3)
    x = rng.standard_normal((20, 3, *SIZE)).astype(np.float32)
    a = clf.logits_from_tensor(x)
    b = np.concatenate([clf.logits_from_tensor(x[i : i + 1, :, :, ::-1].copy()) for i in range(20)])
    np.testing.assert_allclose(a, b[:, [2, 1, 0]], atol=1e-6)


def test_strip_qdq_after_head_on_a_hand_built_graph() -> None:
    from onnx import TensorProto, helper

    from vinenav.training.quantize import float_nodes_after_head, strip_qdq_after_head

    def qdq(name: str, src: str) -> list[onnx.NodeProto]:
        return [
            helper.make_node("QuantizeLinear", [src, "s", "z"], [f"{name}_q"], name=f"{name}Q"),
            helper.make_node(
                "DequantizeLinear", [f"{name}_q", "s", "z"], [f"{name}_dq"], name=f"{name}DQ"
            ),
        ]

    nodes = [
        *qdq("in", "input"),
        helper.make_node("GlobalAveragePool", ["in_dq"], ["pool"], name="pool"),
        *qdq("pool", "pool"),
        helper.make_node("Flatten", ["pool_dq"], ["flat"], name="flat"),
        helper.make_node("Gemm", ["flat", "W", "b"], ["head"], name="head"),
        *qdq("head", "head"),
        helper.make_node("Neg", ["head_dq"], ["logits"], name="neg"),
    ]
    graph = helper.make_graph(
        nodes,
        "g",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, 2, 2])],
        [helper.make_tensor_value_info("logits", TensorProto.FLOAT, [1, 3])],
        [
            helper.make_tensor("s", TensorProto.FLOAT, [], [0.1]),
            helper.make_tensor("z", TensorProto.UINT8, [], [128]),
            helper.make_tensor("W", TensorProto.FLOAT, [3, 3], np.eye(3).flatten().tolist()),
            helper.make_tensor("b", TensorProto.FLOAT, [3], [0.0, 0.0, 0.0]),
        ],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    removed = strip_qdq_after_head(model)
    # The pair before the pooling stays; the pooled features' and the logits' pairs go.
    assert sorted(removed) == ["headDQ", "headQ", "poolDQ", "poolQ"]
    assert [n.name for n in model.graph.node] == ["inQ", "inDQ", "pool", "flat", "head", "neg"]
    assert list(model.graph.node[3].input) == ["pool"]
    assert list(model.graph.node[5].input) == ["head"]
    assert float_nodes_after_head(model) == ["flat", "head", "neg"]
    assert strip_qdq_after_head(model) == []  # nothing left to strip
