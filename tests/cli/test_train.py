"""``vinenav train`` through the CLI: flags over --config, outputs, errors."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import yaml

from vinenav.cli.main import main
from vinenav.datasets.layout import Sample, random_split, write_manifest

pytestmark = pytest.mark.train
torch.set_num_threads(1)


def tiny(root: Path, per_class: int = 6) -> Path:
    rng = np.random.default_rng(0)
    rows = []
    for k, label in enumerate(("left", "center", "right")):
        (root / label).mkdir(parents=True)
        for i in range(per_class):
            img = rng.integers(0, 255, (40, 40, 3), dtype=np.uint8)
            img[:, 10 * k + 5 : 10 * k + 15] = 255
            cv2.imwrite(str(root / label / f"{i}.png"), img)
            rows.append(Sample(f"{label}/{i}.png", label, "sim", "a"))
    write_manifest(root, random_split(rows, 0))
    return root


def test_train_flags_override_config(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = tiny(tmp_path / "d")
    cfg = tmp_path / "c.yaml"
    train = {"epochs": 5, "batch_size": 4, "input_size": [32, 32]}
    cfg.write_text(yaml.safe_dump({"train": train}))
    rc = main(
        [
            "-v",  # INFO logs: which weights the trunk started from
            "train",
            "--config",
            str(cfg),
            "--data",
            str(data),
            "--out",
            str(tmp_path / "r"),
            "--epochs",
            "1",
            "--freeze-blocks",
            "-1",
            "--threads",
            "1",
            "--no-channels-last",
        ]
    )
    assert rc == 0, capsys.readouterr().err
    resolved = yaml.safe_load((tmp_path / "r" / "config.yaml").read_text())["train"]
    assert (resolved["epochs"], resolved["batch_size"], resolved["input_size"]) == (1, 4, [32, 32])
    assert resolved["channels_last"] is False
    assert len(json.loads((tmp_path / "r" / "metrics.json").read_text())["history"]) == 1
    assert (
        "INFO vinenav.training.models: efficientnet_lite0: ImageNet weights from efficientnet-lite0"
        in capsys.readouterr().err
    )


def test_train_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["train", "--out", str(tmp_path / "r")]) == 1
    assert (
        "ERROR: data: no data set given (a folder with manifest.csv)\n" in capsys.readouterr().err
    )
    assert main(["train", "--data", str(tmp_path), "--lr", "-1"]) == 1
    assert "lr: -1.0 must be greater than 0.0" in capsys.readouterr().err
    assert main(["train", "--data", str(tmp_path / "nothing")]) == 1
    assert "no manifest" in capsys.readouterr().err


def test_train_config_errors_name_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = tmp_path / "t.yaml"
    cfg.write_text("train:\n  epochz: 3\n")
    assert main(["train", "--config", str(cfg), "--data", str(tmp_path)]) == 1
    assert capsys.readouterr().err.startswith(f"ERROR: {cfg}: train.epochz: unknown key")
    cfg.write_text("train:\n  epochs: 3\n  epochs: 30\n")
    assert main(["train", "--config", str(cfg), "--data", str(tmp_path)]) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {cfg}: train.epochs: duplicate key (lines 2 and 3); each key may appear once\n"
    )
    cfg.write_bytes(b"train:\n  epochs: \xff\n")
    assert main(["train", "--config", str(cfg), "--data", str(tmp_path)]) == 1
    assert capsys.readouterr().err.startswith(f"ERROR: {cfg}: not UTF-8 text (byte 0xff")


def test_finetune_default_needs_float_weights(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from vinenav.cnn.runtime import DEFAULT_MODEL

    if DEFAULT_MODEL.with_suffix(".safetensors").is_file():
        pytest.skip("the bundled model ships its float weights")
    data = tiny(tmp_path / "d")
    assert main(["train", "--finetune", "default", "--data", str(data)]) == 1
    assert capsys.readouterr().err == (
        "ERROR: --finetune default: default.onnx is an ONNX model and no float weights "
        "(default.safetensors) ship beside it; fine-tune from a training run folder or "
        ".safetensors checkpoint\n"
    )
