"""``vinenav export`` end to end on a small checkpoint and a tiny data set."""

from __future__ import annotations

import json
import re
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from vinenav.cli.main import main
from vinenav.cnn.runtime import OnnxClassifier
from vinenav.datasets.layout import Sample, write_manifest
from vinenav.training.models import build_model, save_checkpoint

pytestmark = pytest.mark.train
torch.set_num_threads(1)


def make_data(root: Path) -> Path:
    rng = np.random.default_rng(0)
    samples = []
    for label, x0 in (("left", 0), ("center", 12), ("right", 24)):
        (root / label).mkdir(parents=True)
        for i in range(6):
            img = rng.integers(0, 60, (36, 36, 3), dtype=np.uint8)
            img[:, x0 : x0 + 12] = 220
            rel = f"{label}/{i}.png"
            cv2.imwrite(str(root / rel), img)
            samples.append(Sample(rel, label, "sim", split="train" if i < 4 else "val"))
    write_manifest(root, samples)
    return root


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("ck")
    data = make_data(root / "data")
    torch.manual_seed(0)
    model = build_model("mobilenetv1_100", pretrained=None, verbose=False).eval()
    save_checkpoint(root / "run", model, (32, 32), 0.2, {"seed": 0}, data_hash="abc")
    return root / "run", data


def test_export_all_variants(
    checkpoint: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run, data = checkpoint
    out = tmp_path / "out"
    argv = [
        "export", str(run), "--out", str(out), "--fp16", "--int8", "--calib", "6",
        "--prune", "0.3", "--finetune-steps", "2", "--data", str(data), "--check", "6",
        "--evaluate", "val",
    ]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    for stem in ("model", "model_fp16", "model_int8", "model_pruned30", "model_pruned30_int8"):
        assert f"{stem}.onnx" in printed
        side = json.loads((out / f"{stem}.json").read_text())
        assert side["arch"] == "mobilenetv1_100"
        assert side["input_size"] == [32, 32]
        assert side["data_hash"] == "abc"
        clf = OnnxClassifier(out / f"{stem}.onnx")
        assert clf.predict(np.zeros((48, 64, 3), np.uint8)).shape == (3,)
    precisions = {s: json.loads((out / f"{s}.json").read_text())["precision"] for s in
                  ("model", "model_fp16", "model_int8", "model_pruned30_int8")}  # fmt: skip
    assert precisions == {
        "model": "fp32",
        "model_fp16": "fp16",
        "model_int8": "int8",
        "model_pruned30_int8": "int8",
    }
    pruned = json.loads((out / "model_pruned30_int8.json").read_text())
    assert pruned["pruned_ratio"] == 0.3
    assert pruned["pruning"]["fine_tune"]["steps"] == 2
    assert pruned["quantization"]["calibration_images"] == 6  # 4 train images per class x 3 -> 6
    fp32 = json.loads((out / "model.json").read_text())
    assert fp32["parity"]["max_abs_diff"] <= 1e-4
    assert fp32["parity"]["n"] == 6  # the 6 validation images
    summary = json.loads((out / "export.json").read_text())
    assert [Path(v["file"]).name for v in summary["variants"]] == [
        "model.onnx",
        "model_fp16.onnx",
        "model_int8.onnx",
        "model_pruned30.onnx",
        "model_pruned30_int8.onnx",
    ]
    base_macs, pruned_macs = summary["variants"][0]["macs"], summary["variants"][3]["macs"]
    assert pruned_macs < 0.7 * base_macs
    for v in summary["variants"]:  # --evaluate: 6 val images each, 1-thread latency
        assert v["eval_n"] == 6
        assert 0.0 <= v["accuracy"] <= 1.0
        assert v["latency_ms"]["repeats"] == 50
    assert summary["variants"][0]["accuracy_drop_points"] == 0.0
    assert summary["variants"][3]["macs_reduction"] == pytest.approx(1 - pruned_macs / base_macs)
    assert (out / "tradeoff.png").stat().st_size > 1000
    # INT8 weights take about a quarter of the fp32 file.
    assert summary["variants"][2]["size_mb"] < 0.4 * summary["variants"][0]["size_mb"]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--prune", "1.5"], r"--prune must be between 0 and 1 \(exclusive\), got 1.5"),
        (["--calib", "0"], r"--calib must be at least 1, got 0"),
        (["--int8"], r"INT8 calibration and the pruning fine-tune need training images"),
    ],
)
def test_export_errors(
    checkpoint: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    extra: list[str],
    message: str,
) -> None:
    run, _ = checkpoint
    assert main(["export", str(run), "--out", str(tmp_path / "o"), *extra]) == 1
    assert re.search("ERROR: " + message, capsys.readouterr().err)


def test_export_missing_checkpoint(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export", str(tmp_path / "nope"), "--out", str(tmp_path / "o")]) == 1
    assert re.search(r"^ERROR: .*nope: no such checkpoint$", capsys.readouterr().err, re.M)


def test_export_bad_data_dir(
    checkpoint: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run, _ = checkpoint
    argv = ["export", str(run), "--out", str(tmp_path / "o"), "--data", str(tmp_path)]
    assert main(argv) == 1
    assert "not a vinenav data set (no manifest.csv)" in capsys.readouterr().err
