"""Evaluation of torch checkpoints and ONNX models on a data set's split."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import pytest
import torch

from vinenav.training.evaluate import evaluate, load_predictor
from vinenav.training.models import build_model, save_checkpoint

pytestmark = pytest.mark.train
torch.set_num_threads(1)


def always_center(path: Path) -> Path:
    """A checkpoint whose head ignores the image and always says 'center'."""
    model = build_model("mobilenetv1_100", verbose=False).eval()
    last = model.head[3]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.copy_(torch.tensor([0.0, 5.0, 0.0]))
    return save_checkpoint(path, model, (32, 32), 0.2)


def test_constant_model_report_by_hand(tiny_dataset: Callable[..., Path], tmp_path: Path) -> None:
    data = tiny_dataset(per_class=20, domains=("a", "b"))  # 14/3/3 per class
    ck = always_center(tmp_path / "run")
    result = evaluate(ck, data, "test", out=tmp_path / "eval")
    assert result["n"] == 9
    assert result["confusion"] == [[0, 3, 0], [0, 3, 0], [0, 3, 0]]
    r = result["report"]
    assert r["accuracy"] == pytest.approx(1 / 3)
    assert r["center"] == {
        "precision": pytest.approx(1 / 3),
        "recall": 1.0,
        "f1": 0.5,
        "support": 3,
    }
    assert r["left"]["precision"] == 0.0
    assert r["macro avg"]["f1"] == pytest.approx(0.5 / 3)
    for name in ("report.json", "report.md", "confusion.png"):
        assert (tmp_path / "eval" / name).exists()
    saved = json.loads((tmp_path / "eval" / "report.json").read_text())
    assert saved["confusion"] == result["confusion"]
    assert sum(d["n"] for d in saved["per_domain"].values()) == 9


def test_onnx_model_gives_the_same_report(
    tiny_dataset: Callable[..., Path], tmp_path: Path
) -> None:
    pytest.importorskip("onnxruntime")
    from vinenav.training.export import export_onnx
    from vinenav.training.models import load_checkpoint

    data = tiny_dataset(per_class=20)
    ck = load_checkpoint(always_center(tmp_path / "run"))
    onnx = tmp_path / "m.onnx"
    export_onnx(ck.model, onnx, ck.input_size, {"arch": ck.arch, "training": {}, "data_hash": ""})
    assert "onnx, fp32" in load_predictor(onnx).name
    result = evaluate(onnx, data)
    assert result["confusion"] == [[0, 3, 0], [0, 3, 0], [0, 3, 0]]
    # Always 'center' with logits (0, 5, 0): confidence e^5 / (e^5 + 2), right a third of the time.
    conf = math.exp(5) / (math.exp(5) + 2)
    assert result["calibration"]["mean_confidence"] == pytest.approx(conf, abs=1e-6)
    assert result["calibration"]["ece"] == pytest.approx(conf - 1 / 3, abs=1e-6)
    sym = result["symmetry"]
    assert (sym["n"], sym["exact_ties"], sym["mirror_average"]) == (9, 0, False)
    assert sym["max_mirror_asymmetry"] == pytest.approx(0.0, abs=1e-6)
    assert "single_pass" not in sym


def test_default_names_the_bundled_model() -> None:
    from vinenav.cnn.runtime import DEFAULT_MODEL, resolve_model

    assert resolve_model("default") == DEFAULT_MODEL
    assert resolve_model(" Default ") == DEFAULT_MODEL
    assert resolve_model("runs/x") == Path("runs/x")


def test_errors(tiny_dataset: Callable[..., Path], tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no such model"):
        load_predictor(tmp_path / "none.onnx")
    data = tiny_dataset(per_class=2)
    ck = always_center(tmp_path / "run")
    with pytest.raises(ValueError, match="no samples in split 'val'"):
        evaluate(ck, data, "val")  # 2 per class: 0.15 * 2 rounds to 0 val samples


def test_mirror_averaging_of_an_onnx_model_cannot_be_switched(tmp_path: Path) -> None:
    model = tmp_path / "m.onnx"
    model.write_bytes(b"not read: refused before loading")
    with pytest.raises(ValueError, match=r"m\.onnx: mirror averaging of an ONNX model is fixed"):
        load_predictor(model, mirror_average=True)
