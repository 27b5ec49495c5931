"""The field-learning figures: accuracy on the new vineyard before and after fine-tuning on
the robot's own labels, the old vineyard's accuracy (forgetting), and the wrong-label share.

``vinenav experiment field RUN_DIR AUTO_DIR`` (:func:`summarise`) reads the ``vinenav evaluate``
JSON reports in RUN_DIR (``before.json``, ``after.json``; ``old_before.json``/``old_after.json``
and ``oracle_after.json`` if present) and AUTO_DIR/autolabel.json, and writes
RUN_DIR/field_learning.json and .png (existing ones only with ``--overwrite``).
``vinenav experiment field --oracle AUTO_DIR OUT_DIR`` (:func:`oracle_copy`; an existing
OUT_DIR only with ``--overwrite``) copies the auto-labelled frames relabelled with the
simulator's truth: fine-tuned on the same frames, it shows what the wrong labels cost.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.core.types import LABELS
from vinenav.datasets.autolabel import truth_label
from vinenav.datasets.layout import read_manifest, write_manifest
from vinenav.errors import DatasetError


def accuracy(confusion: list[list[int]]) -> float:
    """Share of the diagonal of a confusion matrix (rows: truth)."""
    cm = np.asarray(confusion, dtype=np.int64)
    if cm.ndim != 2 or cm.shape[0] != cm.shape[1] or cm.sum() == 0:
        raise ValueError(f"not a non-empty square confusion matrix: shape {cm.shape}")
    return float(np.trace(cm) / cm.sum())


def recall(confusion: list[list[int]]) -> dict[str, float]:
    cm = np.asarray(confusion, dtype=np.float64)
    rows = cm.sum(axis=1)
    return {k: float(cm[i, i] / rows[i]) if rows[i] else float("nan") for i, k in enumerate(LABELS)}


def oracle_copy(
    auto_dir: str | Path, out_dir: str | Path, boundary_deg: float = 7.0, overwrite: bool = False
) -> dict[str, int]:
    """The auto-labelled frames with their true labels and true yaw, same splits.

    The truth is AUTO_DIR/truth.csv (written by the simulator's auto-labeller); a data set
    without one (written before it existed) takes ``yaw_deg`` as the truth."""
    from vinenav.experiments.field_learning import read_truth
    from vinenav.io.outputs import claim_output

    src, dst = Path(auto_dir), Path(out_dir)
    # An existing OUT_DIR is replaced only when asked (nothing lost), never the input itself.
    claim_output(dst, overwrite=overwrite, inputs=[src])
    # Every frame's truth is found before an existing OUT_DIR goes: an input that fails
    # keeps it.
    truth = read_truth(src)
    samples = []
    for s in read_manifest(src):
        yaw = truth.get(s.path, None if truth else s.yaw_deg)
        if yaw is None:
            where = f"{src / 'truth.csv'}" if truth else "its manifest row"
            raise DatasetError(f"{src}: {s.path} has no true yaw in {where}, nothing to relabel")
        label = truth_label(yaw, boundary_deg)
        samples.append(replace(s, label=label, source="sim", yaw_deg=yaw, correct=True))
    if dst.exists():
        shutil.rmtree(dst)
    for i, s in enumerate(samples):
        rel = f"{s.label}/{Path(s.path).name}"
        (dst / s.label).mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src / s.path, dst / rel)
        samples[i] = replace(s, path=rel)
    write_manifest(dst, samples)
    return {k: sum(s.label == k for s in samples) for k in LABELS}


def read_report(path: Path, keys: tuple[str, ...], what: str) -> dict[str, Any]:
    """The JSON object in ``path`` with ``keys``; a DatasetError naming the file otherwise."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{path}: not JSON ({exc}); expected {what}") from exc
    missing = [k for k in keys if not isinstance(data, dict) or k not in data]
    if missing:
        raise DatasetError(f"{path}: no {', '.join(map(repr, missing))}; expected {what}")
    return data


#: What the summary takes from an evaluate report and from the auto-label report.
_EVALUATE = "a 'vinenav evaluate --json' report"
_AUTOLABEL_KEYS: tuple[str, ...] = ("domain", "labelled", "labels", "wrong_share")
_AUTOLABEL_KEYS += ("wrong_share_by_label", "truth_boundary_deg")


def _read(path: Path, keys: tuple[str, ...] = ("confusion",)) -> dict[str, Any] | None:
    """An evaluate report in RUN_DIR (None when absent), checked as :func:`read_report`."""
    return read_report(path, keys, _EVALUATE) if path.exists() else None


#: The reports :func:`summarise` reads in RUN_DIR (the last three where present).
REPORTS = ("before", "after", "old_before", "old_after", "oracle_after")


def summarise(run_dir: str | Path, auto_dir: str | Path, overwrite: bool = False) -> dict[str, Any]:
    """The summary (see the module docstring); writes RUN_DIR/field_learning.json and .png,
    existing ones only with ``overwrite``."""
    from vinenav.io.outputs import claim_outputs, write_text

    run, auto = Path(run_dir), Path(auto_dir)
    reads = [*(run / f"{name}.json" for name in REPORTS), auto / "autolabel.json"]
    json_out, png_out = run / "field_learning.json", run / "field_learning.png"
    claim_outputs([json_out, png_out], overwrite=overwrite, inputs=reads)
    before = _read(run / "before.json", ("n", "confusion"))
    after = _read(run / "after.json")
    if before is None or after is None:
        raise FileNotFoundError(
            f"{run}: before.json and after.json (vinenav evaluate --json) needed"
        )
    if not (auto / "autolabel.json").exists():
        raise FileNotFoundError(f"{auto / 'autolabel.json'}: no auto-label report")
    labels = read_report(auto / "autolabel.json", _AUTOLABEL_KEYS, "vinenav autolabel's report")
    out: dict[str, Any] = {
        "new_vineyard": labels["domain"],
        "test_frames": before["n"],
        "accuracy_before": accuracy(before["confusion"]),
        "accuracy_after": accuracy(after["confusion"]),
        "recall_before": recall(before["confusion"]),
        "recall_after": recall(after["confusion"]),
        "auto_labels": labels["labelled"],
        "auto_labels_by_class": labels["labels"],
        "wrong_auto_label_share": labels["wrong_share"],
        "wrong_share_by_label": labels["wrong_share_by_label"],
        "truth_boundary_deg": labels["truth_boundary_deg"],
        "confusion_before": before["confusion"],
        "confusion_after": after["confusion"],
    }
    old_before, old_after = _read(run / "old_before.json"), _read(run / "old_after.json")
    if old_before is not None and old_after is not None:
        out["old_accuracy_before"] = accuracy(old_before["confusion"])
        out["old_accuracy_after"] = accuracy(old_after["confusion"])
    oracle = _read(run / "oracle_after.json")
    if oracle is not None:  # the same frames, fine-tuned with their true labels
        out["accuracy_oracle"] = accuracy(oracle["confusion"])
        out["recall_oracle"] = recall(oracle["confusion"])
    write_text(json_out, json.dumps(out, indent=2) + "\n", overwrite=overwrite)
    plot(out, png_out)
    return out


def plot(summary: dict[str, Any], path: Path) -> None:
    from vinenav.viz.figure import figure

    with figure(path, 1, 2, figsize=(9, 3.5)) as (_, (ax1, ax2)):
        names = ["all", *LABELS]
        b = [summary["accuracy_before"], *(summary["recall_before"][k] for k in LABELS)]
        a = [summary["accuracy_after"], *(summary["recall_after"][k] for k in LABELS)]
        x = np.arange(len(names))
        bars = [(b, "before"), (a, "after (auto-labels)")]
        if "accuracy_oracle" in summary:
            o = [summary["accuracy_oracle"], *(summary["recall_oracle"][k] for k in LABELS)]
            bars.append((o, "after (true labels)"))
        width = 0.8 / len(bars)
        for i, (vals, name) in enumerate(bars):
            ax1.bar(x + (i - (len(bars) - 1) / 2) * width, vals, width, label=name)
        ax1.set_xticks(x, ["accuracy", *(f"recall {k}" for k in LABELS)], fontsize=8)
        ax1.set_ylim(0, 1)
        ax1.set_title(f"CNN on '{summary['new_vineyard']}' ({summary['test_frames']} test frames)")
        ax1.legend(fontsize=8)
        counts = summary["auto_labels_by_class"]
        wrong = summary["wrong_share_by_label"]
        ax2.bar(LABELS, [counts[k] for k in LABELS], color="tab:green", label="auto-labels")
        wrong_counts = [counts[k] * wrong.get(k, 0.0) for k in LABELS]
        ax2.bar(LABELS, wrong_counts, color="tab:red", label="wrong")
        share = 100 * (summary["wrong_auto_label_share"] or 0)
        ax2.set_title(f"auto-labels: {share:.1f} % wrong")
        ax2.legend(fontsize=8)
