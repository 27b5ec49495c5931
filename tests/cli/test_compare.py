"""``vinenav compare``: Table 3 rows, counted and (for one tiny run) trained."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from vinenav.cli.main import main
from vinenav.datasets.layout import Sample, random_split, write_manifest

pytestmark = pytest.mark.train
torch.set_num_threads(1)


def test_counts_without_training(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["compare", "--no-train", "--archs", "mobilenetv1_100", "--out", str(tmp_path)])
    assert rc == 0
    row = json.loads((tmp_path / "compare.json").read_text())[0]
    assert row["parameters"] == 3_492_035  # the paper's count
    # MobileNet (Howard et al. 2017, Table 1): 569 M multiply-adds at 224 px = 1.14 GFLOPs
    assert row["gflops"] == pytest.approx(1.138, abs=0.005)
    md = (tmp_path / "compare.md").read_text()
    assert "| mobilenetv1_100 | 3,492,035 | 1.136 | 224x224 | - | - | not trained | - |" in md
    assert md in capsys.readouterr().out


def test_one_tiny_training(tmp_path: Path) -> None:
    rows = []
    for k, label in enumerate(("left", "center", "right")):
        (tmp_path / "d" / label).mkdir(parents=True)
        for i in range(7):
            img = np.full((32, 32, 3), 40 * k + i, np.uint8)
            cv2.imwrite(str(tmp_path / "d" / label / f"{i}.png"), img)
            rows.append(Sample(f"{label}/{i}.png", label, "sim"))
    write_manifest(tmp_path / "d", random_split(rows, 0))  # 5 / 1 / 1 per class
    rc = main(
        [
            "compare",
            "--archs",
            "mobilenetv2_100",
            "--data",
            str(tmp_path / "d"),
            "--out",
            str(tmp_path / "c"),
            "--epochs",
            "1",
            "--input-size",
            "32",
            "32",
            "--batch-size",
            "5",
            "--threads",
            "1",
        ]
    )
    assert rc == 0
    row = json.loads((tmp_path / "c" / "compare.json").read_text())[0]
    assert (row["pretrained"], row["epochs"], row["test_n"]) == ("none", 1, 3)
    assert row["accuracy"] in (0.0, 1 / 3, 2 / 3, 1.0)
    assert (tmp_path / "c" / "mobilenetv2_100" / "eval" / "report.md").exists()


def test_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", "--archs", "resnet50", "--out", str(tmp_path)]) == 1
    assert "ERROR: data: training for the comparison needs a data set\n" in capsys.readouterr().err
    assert main(["compare", "--no-train", "--weights", "resnet50", "--out", str(tmp_path)]) == 1
    assert "--weights takes ARCH=WEIGHTS, got 'resnet50'" in capsys.readouterr().err
