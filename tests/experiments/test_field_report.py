"""The field-learning summary, from evaluation and auto-label reports written here."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vinenav.errors import DatasetError, OutputError
from vinenav.experiments.field_report import accuracy, recall, summarise


def test_accuracy_and_recall_of_a_confusion_matrix() -> None:
    cm = [[8, 2, 0], [1, 9, 0], [0, 5, 5]]  # rows: truth left, center, right
    assert accuracy(cm) == pytest.approx(22 / 30)
    assert recall(cm) == pytest.approx({"left": 0.8, "center": 0.9, "right": 0.5})
    with pytest.raises(
        ValueError, match=r"not a non-empty square confusion matrix: shape \(1, 2\)"
    ):
        accuracy([[1, 2]])


def write(path: Path, data: dict[str, object]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))


def test_summary_json_and_plot(tmp_path: Path) -> None:
    run, auto = tmp_path / "run", tmp_path / "auto"
    write(run / "before.json", {"n": 30, "confusion": [[4, 6, 0], [0, 10, 0], [0, 8, 2]]})
    write(run / "after.json", {"n": 30, "confusion": [[9, 1, 0], [0, 10, 0], [0, 2, 8]]})
    write(run / "old_before.json", {"n": 3, "confusion": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]})
    write(run / "old_after.json", {"n": 3, "confusion": [[1, 0, 0], [0, 1, 0], [0, 1, 0]]})
    write(run / "oracle_after.json", {"n": 30, "confusion": [[10, 0, 0], [0, 10, 0], [0, 1, 9]]})
    write(
        auto / "autolabel.json",
        {
            "domain": "dormant",
            "labelled": 20,
            "labels": {"left": 8, "center": 6, "right": 6},
            "wrong_share": 0.1,
            "wrong_share_by_label": {"left": 0.125, "center": 0.0, "right": 1 / 6},
            "truth_boundary_deg": 7.0,
        },
    )
    returned = summarise(run, auto)
    out = json.loads((run / "field_learning.json").read_text())
    assert out == returned
    assert out["accuracy_before"] == pytest.approx(16 / 30)
    assert out["accuracy_after"] == pytest.approx(27 / 30)
    assert out["recall_after"]["right"] == pytest.approx(0.8)
    assert (out["old_accuracy_before"], out["old_accuracy_after"]) == (1.0, pytest.approx(2 / 3))
    assert (out["new_vineyard"], out["wrong_auto_label_share"]) == ("dormant", 0.1)
    assert out["accuracy_oracle"] == pytest.approx(29 / 30)
    assert (run / "field_learning.png").stat().st_size > 1000


def test_missing_reports_are_named(tmp_path: Path) -> None:
    with pytest.raises(
        FileNotFoundError, match=r"before.json and after.json \(vinenav evaluate --json\)"
    ):
        summarise(tmp_path, tmp_path)
    write(tmp_path / "before.json", {"n": 1, "confusion": [[1, 0, 0], [0, 0, 0], [0, 0, 0]]})
    write(tmp_path / "after.json", {"n": 1, "confusion": [[1, 0, 0], [0, 0, 0], [0, 0, 0]]})
    with pytest.raises(FileNotFoundError, match=r"autolabel.json: no auto-label report"):
        summarise(tmp_path, tmp_path / "auto")


def test_malformed_reports_are_named_with_the_missing_keys(tmp_path: Path) -> None:
    cm = [[1, 0, 0], [0, 0, 0], [0, 0, 0]]
    write(tmp_path / "before.json", {"confusion": cm})  # no "n"
    write(tmp_path / "after.json", {"n": 1, "confusion": cm})
    with pytest.raises(DatasetError, match=r"before.json: no 'n'; expected a 'vinenav evaluate"):
        summarise(tmp_path, tmp_path)
    write(tmp_path / "before.json", {"n": 1, "confusion": cm})
    write(tmp_path / "autolabel.json", {"domain": "dormant", "labelled": 1})
    with pytest.raises(
        DatasetError,
        match=r"autolabel.json: no 'labels', 'wrong_share', 'wrong_share_by_label', "
        r"'truth_boundary_deg'; expected vinenav autolabel's report",
    ):
        summarise(tmp_path, tmp_path)


def test_oracle_copy_relabels_with_the_truth(tmp_path: Path) -> None:
    import numpy as np

    from vinenav.datasets.layout import read_manifest
    from vinenav.datasets.writer import AutoLabelWriter
    from vinenav.experiments.field_report import oracle_copy

    img = np.zeros((4, 4, 3), np.uint8)
    w = AutoLabelWriter(tmp_path / "auto", domain="dormant")
    w.add(img, "left", 0.0, 70.0, yaw_deg=-20.0, correct=False)  # truly looking right
    w.add(img, "center", 1.0, 2.0, yaw_deg=3.0, correct=True)
    assert oracle_copy(tmp_path / "auto", tmp_path / "oracle") == {
        "left": 0,
        "center": 1,
        "right": 1,
    }
    rows = read_manifest(tmp_path / "oracle")
    assert [(r.path, r.label, r.correct) for r in rows] == [
        ("right/auto_dormant_000000.png", "right", True),
        ("center/auto_dormant_000001.png", "center", True),
    ]
    assert (tmp_path / "oracle" / rows[0].path).is_file()
    # The copy is not replaced unless asked (nothing lost).
    with pytest.raises(OutputError, match=r"oracle exists; pass --overwrite to replace it"):
        oracle_copy(tmp_path / "auto", tmp_path / "oracle")
    with pytest.raises(OutputError, match=r"auto is the input of this command"):
        oracle_copy(tmp_path / "auto", tmp_path / "auto", overwrite=True)
    w.add(img, "right", 2.0, -70.0)  # no truth
    with pytest.raises(
        ValueError, match=r"auto_dormant_000002.png has no true yaw in its manifest row"
    ):
        oracle_copy(tmp_path / "auto", tmp_path / "oracle", overwrite=True)


def test_oracle_copy_takes_the_truth_file_not_the_robots_yaw(tmp_path: Path) -> None:
    import numpy as np

    from vinenav.datasets.layout import read_manifest
    from vinenav.datasets.writer import AutoLabelWriter
    from vinenav.experiments.field_learning import append_truth
    from vinenav.experiments.field_report import oracle_copy

    img = np.zeros((4, 4, 3), np.uint8)
    auto = tmp_path / "auto"
    w = AutoLabelWriter(auto, domain="dormant")
    # The robot's yaw (from d) says left; the simulator's truth says centre, then right.
    a = w.add(img, "left", 0.0, 70.0, yaw_deg=16.0, correct=False)
    append_truth(auto, a.path, 4.5)
    b = w.add(img, "left", 1.0, 60.0, yaw_deg=14.0, correct=False)
    append_truth(auto, b.path, -8.0)
    assert (auto / "truth.csv").read_text() == (
        "path,yaw_deg\nleft/auto_dormant_000000.png,4.500\nleft/auto_dormant_000001.png,-8.000\n"
    )
    assert oracle_copy(auto, tmp_path / "oracle") == {"left": 0, "center": 1, "right": 1}
    rows = read_manifest(tmp_path / "oracle")
    assert [(r.path, r.label, r.yaw_deg) for r in rows] == [
        ("center/auto_dormant_000000.png", "center", 4.5),
        ("right/auto_dormant_000001.png", "right", -8.0),
    ]
    c = w.add(img, "right", 2.0, -70.0, yaw_deg=-17.0)  # in the manifest, not in truth.csv
    with pytest.raises(ValueError, match=r"auto_dormant_000002.png has no true yaw in .*truth.csv"):
        oracle_copy(auto, tmp_path / "oracle", overwrite=True)
    assert c.path == "right/auto_dormant_000002.png"
    # The failed copy left the earlier one as it was.
    assert read_manifest(tmp_path / "oracle") == rows
    assert (tmp_path / "oracle" / rows[1].path).is_file()


def test_truth_file_errors_name_the_line(tmp_path: Path) -> None:
    from vinenav.experiments.field_learning import read_truth

    assert read_truth(tmp_path) == {}
    (tmp_path / "truth.csv").write_text("file,yaw\n")
    with pytest.raises(ValueError, match=r"truth.csv: header must be 'path,yaw_deg'"):
        read_truth(tmp_path)
    (tmp_path / "truth.csv").write_text("path,yaw_deg\na/b.png,1.5\na/c.png,x\n")
    with pytest.raises(ValueError, match=r"truth.csv:3: could not convert string to float"):
        read_truth(tmp_path)
    (tmp_path / "truth.csv").write_text("path,yaw_deg\nnocomma\n")
    with pytest.raises(ValueError, match=r"truth.csv:2: expected 'path,yaw_deg'"):
        read_truth(tmp_path)
    (tmp_path / "truth.csv").write_text("path,yaw_deg\na,b.png,-2.25\n")
    assert read_truth(tmp_path) == {"a,b.png": -2.25}
