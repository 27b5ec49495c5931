"""ONNX export of small torch models: parity with ONNX Runtime and the sidecar written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

from vinenav.cnn.runtime import OnnxClassifier
from vinenav.core.types import LABELS
from vinenav.training.export import ExportError, compare_logits, export_onnx, random_inputs

pytestmark = pytest.mark.train
torch.set_num_threads(1)


def small_cnn(seed: int = 0) -> nn.Module:
    torch.manual_seed(seed)
    return nn.Sequential(
        nn.Conv2d(3, 8, 3, stride=2, padding=1),
        nn.BatchNorm2d(8),
        nn.ReLU(),
        nn.Conv2d(8, 16, 3, stride=2, padding=1, groups=8),
        nn.BatchNorm2d(16),
        nn.ReLU(),
        nn.AdaptiveAvgPool2d(1),
        nn.Flatten(),
        nn.Linear(16, 3),
    ).eval()


SIDECAR = {"arch": "small_cnn", "mean": [0.5, 0.5, 0.5], "std": [0.25, 0.25, 0.25]}


def test_export_parity_and_sidecar(tmp_path: Path) -> None:
    model = small_cnn()
    side = export_onnx(model, tmp_path / "m.onnx", (32, 24), SIDECAR)
    assert side.precision == "fp32"
    assert side.input_size == (32, 24)
    assert side.labels == LABELS
    assert side.mean == (0.5, 0.5, 0.5)
    assert side.opset == 17
    assert side.parity is not None and side.parity.reference == "torch fp32"
    assert side.parity.max_abs_diff <= 1e-4 * max(1.0, side.parity.logit_scale or 0.0)
    assert side.parity.class_agreement == 1.0
    on_disk = json.loads((tmp_path / "m.json").read_text())
    assert on_disk["arch"] == "small_cnn"
    assert on_disk["pruned_ratio"] == 0.0

    # The runtime with the sidecar reproduces torch on a real frame, preprocessing included.
    rgb = np.zeros((64, 48, 3), np.uint8)
    rgb[:, :24] = 200
    clf = OnnxClassifier(tmp_path / "m.onnx")
    x = clf.preprocess(rgb)
    # 200/255 -> (0.7843 - 0.5) / 0.25 = 1.1373 on the left half; (0 - 0.5)/0.25 = -2 right
    np.testing.assert_allclose(x[0, :, 5, :12], 1.137255, atol=1e-5)
    np.testing.assert_allclose(x[0, :, 5, 12:], -2.0, atol=1e-6)
    with torch.inference_mode():
        ref = torch.softmax(model(torch.from_numpy(x)), dim=1)[0].numpy()
    np.testing.assert_allclose(clf.predict(rgb), ref, atol=1e-5)


def test_export_dynamic_batch(tmp_path: Path) -> None:
    export_onnx(small_cnn(), tmp_path / "m.onnx", (16, 16), SIDECAR)
    clf = OnnxClassifier(tmp_path / "m.onnx")
    assert clf.logits_from_tensor(random_inputs((16, 16), n=5)).shape == (5, 3)


class Stateful(nn.Module):
    """Scales its output by a call counter: the trace freezes the counter, torch does not."""

    def __init__(self) -> None:
        super().__init__()
        self.inner = small_cnn()
        self.calls = 0

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        self.calls += 1
        return self.inner(x) * float(self.calls)


def test_parity_failure_raises_and_removes_the_file(tmp_path: Path) -> None:
    with pytest.raises(ExportError, match=r"m\.onnx: ONNX Runtime logits differ from torch by"):
        export_onnx(Stateful(), tmp_path / "m.onnx", (16, 16), SIDECAR)
    assert not (tmp_path / "m.onnx").exists()
    assert not (tmp_path / "m.json").exists()


def test_export_argument_errors(tmp_path: Path) -> None:
    with pytest.raises(ExportError, match=r"m\.pt: the output must be an \.onnx file"):
        export_onnx(small_cnn(), tmp_path / "m.pt", (16, 16), SIDECAR)
    bad = random_inputs((8, 8), 2)
    with pytest.raises(ExportError, match=r"inputs must be N x 3 x 16 x 16, got \(2, 3, 8, 8\)"):
        export_onnx(small_cnn(), tmp_path / "m.onnx", (16, 16), SIDECAR, parity_inputs=bad)


def test_compare_logits_by_hand() -> None:
    a = np.array([[1.0, 2.0, 0.0], [3.0, 0.0, 0.0]], np.float32)
    b = np.array([[1.0, 1.5, 2.0], [3.25, 0.0, 0.0]], np.float32)
    assert compare_logits(a, b) == {"max_abs_diff": 2.0, "class_agreement": 0.5, "n": 2}
    with pytest.raises(ExportError, match=r"output shapes differ: \(2, 3\) vs \(1, 3\)"):
        compare_logits(a, b[:1])


class Scaled(nn.Module):
    """Logits in the hundreds, like a confident trained network."""

    def __init__(self) -> None:
        super().__init__()
        self.inner = small_cnn()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.inner(x) * 1000.0


def test_parity_bound_scales_with_the_logits(tmp_path: Path) -> None:
    side = export_onnx(Scaled(), tmp_path / "m.onnx", (16, 16), SIDECAR)
    par = side.parity
    assert par is not None and par.logit_scale is not None and par.logit_scale > 1.0
    assert par.tolerance == pytest.approx(1e-4 * par.logit_scale)
    assert par.max_rel_diff == pytest.approx(par.max_abs_diff / par.logit_scale)


def test_mirror_averaged_vinenet_exports_its_symmetry(tmp_path: Path) -> None:
    from vinenav.training.models import build_model

    model = build_model("efficientnet_lite0", verbose=False).eval()
    model.mirror_average = True
    side = export_onnx(model, tmp_path / "m.onnx", (48, 64), {**SIDECAR, "mirror_average": True})
    assert side.parity is not None and side.parity.class_agreement == 1.0
    assert json.loads((tmp_path / "m.json").read_text())["mirror_average"] is True
    clf = OnnxClassifier(tmp_path / "m.onnx")
    x = random_inputs((48, 64), n=2, seed=3)
    out = clf.logits_from_tensor(x)
    mirrored = clf.logits_from_tensor(np.ascontiguousarray(x[:, :, :, ::-1]))
    # A mirrored frame swaps left and right (LABELS order: left, center, right).
    np.testing.assert_allclose(mirrored, out[:, [2, 1, 0]], atol=1e-4)
