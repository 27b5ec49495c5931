"""``vinenav experiment field``: the field-learning summary and the oracle copy."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vinenav.cli import main as cli
from vinenav.datasets.writer import AutoLabelWriter

DIAGONAL = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]


def write(path: Path, data: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))


def test_field_summary_prints_everything_but_the_matrices(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run, auto = tmp_path / "run", tmp_path / "auto"
    write(run / "before.json", {"n": 4, "confusion": [[1, 1, 0], [0, 1, 0], [0, 0, 1]]})
    write(run / "after.json", {"n": 3, "confusion": DIAGONAL})
    labels = {"left": 1, "center": 1, "right": 1}
    write(
        auto / "autolabel.json",
        {
            "domain": "dormant",
            "labelled": 3,
            "labels": labels,
            "wrong_share": 0.0,
            "wrong_share_by_label": {},
            "truth_boundary_deg": 7.0,
        },
    )
    assert cli.main(["experiment", "field", str(run), str(auto)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert (printed["accuracy_before"], printed["accuracy_after"]) == (0.75, 1.0)  # 3/4, 3/3
    assert not any(k.startswith("confusion") for k in printed)
    assert json.loads((run / "field_learning.json").read_text())["confusion_after"] == DIAGONAL
    # --json: the whole summary (matrices too) where scripts/measure.py wants it, kept after.
    # The summary in RUN_DIR is kept unless --overwrite.
    assert cli.main(["experiment", "field", str(run), str(auto)]) == 1
    assert f"{run / 'field_learning.json'} exists; pass --overwrite" in capsys.readouterr().err
    out = tmp_path / "summary.json"
    argv = ["experiment", "field", str(run), str(auto), "--json", str(out), "--overwrite"]
    assert cli.main(argv) == 0
    capsys.readouterr()
    assert json.loads(out.read_text())["confusion_before"] == [[1, 1, 0], [0, 1, 0], [0, 0, 1]]
    assert cli.main(["experiment", "field", str(run), str(auto), "--json", str(out)]) == 1
    assert f"{out} exists; pass --overwrite to replace it" in capsys.readouterr().err
    # Never one of its inputs, whatever --overwrite says.
    report = run / "before.json"
    kept = report.read_text()
    argv = ["experiment", "field", str(run), str(auto), "--json", str(report), "--overwrite"]
    assert cli.main(argv) == 1
    assert f"{report} is the input of this command" in capsys.readouterr().err
    assert report.read_text() == kept


def test_field_oracle_copies_with_the_true_labels(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    w = AutoLabelWriter(tmp_path / "auto", domain="dormant")
    w.add(np.zeros((4, 4, 3), np.uint8), "left", 0.0, 70.0, yaw_deg=-20.0, correct=False)
    argv = ["experiment", "field", "--oracle", str(tmp_path / "auto"), str(tmp_path / "o")]
    assert cli.main(argv) == 0
    assert json.loads(capsys.readouterr().out) == {"left": 0, "center": 0, "right": 1}


def test_field_needs_two_folders(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["experiment", "field", "only-one"])
    assert exc.value.code == 2
    assert "the following arguments are required: AUTO_DIR|OUT_DIR" in capsys.readouterr().err
