"""``vinenav evaluate`` through the CLI: markdown on stdout, JSON and PNG files."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from vinenav.cli.main import main
from vinenav.datasets.layout import Sample, write_manifest
from vinenav.training.models import build_model, save_checkpoint

pytestmark = pytest.mark.train
torch.set_num_threads(1)


def data_with_test_split(root: Path) -> Path:
    rows = []
    for label in ("left", "center", "right"):
        (root / label).mkdir(parents=True)
        for i in range(2):
            cv2.imwrite(str(root / label / f"{i}.png"), np.full((24, 32, 3), 90 * i, np.uint8))
            rows.append(Sample(f"{label}/{i}.png", label, "sim", "x", split="test"))
    write_manifest(root, rows)
    return root


def always(label_index: int, path: Path) -> Path:
    model = build_model("mobilenetv2_100", verbose=False).eval()
    bias = torch.zeros(3)
    bias[label_index] = 4.0
    with torch.no_grad():
        model.head[3].weight.zero_()
        model.head[3].bias.copy_(bias)
    return save_checkpoint(path, model, (32, 32), 0.2)


def test_evaluate_writes_table_json_and_png(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = data_with_test_split(tmp_path / "d")
    model = always(2, tmp_path / "m")  # always "right"
    rc = main(
        [
            "evaluate",
            str(model),
            "--data",
            str(data),
            "--json",
            str(tmp_path / "r.json"),
            "--out",
            str(tmp_path / "e"),
        ]
    )
    assert rc == 0
    out = capsys.readouterr().out
    assert "| right | 0.3333 | 1.0000 | 0.5000 | 2 |" in out
    assert "| accuracy | | | 0.3333 | 6 |" in out
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["confusion"] == [[0, 0, 2], [0, 0, 2], [0, 0, 2]]
    assert (tmp_path / "e" / "confusion.png").stat().st_size > 0


def test_evaluate_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = data_with_test_split(tmp_path / "d")
    assert main(["evaluate", str(tmp_path / "none"), "--data", str(data)]) == 1
    assert "no such model" in capsys.readouterr().err
    model = always(0, tmp_path / "m")
    assert main(["evaluate", str(model), "--data", str(data), "--split", "val"]) == 1
    assert "no samples in split 'val'" in capsys.readouterr().err


def test_evaluate_reads_nothing_outside_the_data_set(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The review saw evaluate open "set/../outside_secret.png" (strace); now the row is refused.
    data = data_with_test_split(tmp_path / "d")
    secret = tmp_path / "outside_secret.png"
    cv2.imwrite(str(secret), np.zeros((24, 32, 3), np.uint8))
    manifest = data / "manifest.csv"
    manifest.write_text(manifest.read_text().replace("left/0.png", str(secret)))
    model = always(0, tmp_path / "m")
    assert main(["evaluate", str(model), "--data", str(data)]) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {manifest}:2: path '{secret}' leaves the data set (an absolute path); "
        "rows must be relative paths inside its folder\n"
    )


def held_apart_format(root: Path) -> Path:
    """A folder exactly as the held-apart real photos come: class folders and a manifest with
    only the columns path,label,source,domain,split,yaw_deg."""
    rng = np.random.default_rng(3)
    lines = ["path,label,source,domain,split,yaw_deg"]
    for label, yaw in (("left", 22.0), ("center", 0.0), ("right", -22.0)):
        (root / label).mkdir(parents=True)
        for i in range(2):
            img = rng.integers(0, 255, (60, 80, 3), dtype=np.uint8)
            cv2.imwrite(str(root / label / f"v{i}.jpg"), img)
            lines.append(f"{label}/v{i}.jpg,{label},real,vy{i},test,{yaw}")
    (root / "manifest.csv").write_text("\n".join(lines) + "\n")
    return root


def test_evaluate_default_names_the_bundled_model(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from vinenav.cnn.runtime import load_classifier
    from vinenav.training.data import read_rgb

    data = held_apart_format(tmp_path / "real")
    out = tmp_path / "r.json"
    assert (
        main(["evaluate", "default", "--data", str(data), "--split", "test", "--json", str(out)])
        == 0
    )
    report = json.loads(out.read_text())
    assert report["labels"] == ["left", "center", "right"]
    # The confusion counts what the bundled model (as sim/run load it) says on each frame.
    clf = load_classifier("default")
    assert clf is not None
    expected = np.zeros((3, 3), int)
    for t, label in enumerate(report["labels"]):
        for i in range(2):
            expected[t, int(clf.predict(read_rgb(data / label / f"v{i}.jpg")).argmax())] += 1
    assert report["confusion"] == expected.tolist()
    assert report["n"] == 6
    assert sorted(report["per_domain"]) == ["vy0", "vy1"]


def test_evaluate_refuses_no_model(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = held_apart_format(tmp_path / "real")
    assert main(["evaluate", "none", "--data", str(data)]) == 1
    assert capsys.readouterr().err == (
        "ERROR: model 'none': nothing to evaluate (name 'default' or a path)\n"
    )
