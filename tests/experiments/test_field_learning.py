"""Collecting auto-labels in the simulator, each checked against the ground truth."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from vinenav.datasets.autolabel import truth_label
from vinenav.datasets.layout import read_manifest

pytestmark = pytest.mark.sim


def test_collect_labels_frames_and_judges_them(tmp_path: Path) -> None:
    from vinenav.experiments.field_learning import collect, read_truth

    out = tmp_path / "auto"
    report = collect(out, "young_leaves", 6, seed=2, image_scale=0.25, progress=False)
    rows = read_manifest(out)
    truth = read_truth(out)
    assert report.labelled == len(rows) == len(truth) == 6
    assert sorted(truth) == sorted(r.path for r in rows)
    assert {r.source for r in rows} == {"auto"} and {r.domain for r in rows} == {"young_leaves"}
    assert {r.split for r in rows} <= {"train", "val"}
    for r in rows:
        assert (tmp_path / "auto" / r.path).is_file()
        assert r.d_px is not None and r.yaw_deg is not None
        # The rule: d > 0 -> left, d < 0 -> right, |d| < 0.06 * 160 px -> center.
        expected = "center" if abs(r.d_px) < 9.6 else "left" if r.d_px > 0 else "right"
        assert r.label == expected
        # The manifest's yaw is the robot's own: atan(d / fx), the configured D435 colour lens
        # (fx 617.42 px at 640 px) scaled to the 160 px frame, fx 154.356 px.
        assert r.yaw_deg == pytest.approx(math.degrees(math.atan2(r.d_px, 154.3556)), abs=1e-3)
        # The truth (truth.csv, never trained on): the yaw's class at the 7 deg boundary.
        assert r.correct == (truth_label(truth[r.path], 7.0) == r.label)
    summary = report.as_dict()
    assert summary["truth_boundary_deg"] == 7.0
    assert sum(summary["wrong"].values()) == sum(1 for r in rows if not r.correct)
    assert summary["decisions"]["labelled"] == 6


def test_collect_refuses_nonsense(tmp_path: Path) -> None:
    from vinenav.experiments.field_learning import collect

    with pytest.raises(ValueError, match=r"number of labels 0 must be positive"):
        collect(tmp_path, "dormant", 0)
