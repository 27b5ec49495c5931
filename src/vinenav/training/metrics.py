"""Classification metrics in numpy: the paper's Table 2 from a confusion matrix.

Rows of the confusion matrix are the true class, columns the predicted one. A class
with no predictions (or no samples) gets precision (recall) 0, as scikit-learn's
``zero_division=0`` does, so a report never contains NaN.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def confusion_matrix(
    y_true: Sequence[int] | np.ndarray, y_pred: Sequence[int] | np.ndarray, n_classes: int
) -> np.ndarray:
    t = np.asarray(y_true, dtype=np.int64)
    p = np.asarray(y_pred, dtype=np.int64)
    if t.shape != p.shape or t.ndim != 1:
        raise ValueError(
            f"y_true and y_pred must be 1-D of one length, got {t.shape} and {p.shape}"
        )
    for name, v in (("y_true", t), ("y_pred", p)):
        if v.size and (v.min() < 0 or v.max() >= n_classes):
            raise ValueError(f"{name} has a class outside 0..{n_classes - 1}")
    cm = np.zeros((n_classes, n_classes), dtype=np.int64)
    np.add.at(cm, (t, p), 1)
    return cm


def _div(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return np.divide(a, b, out=np.zeros(np.broadcast(a, b).shape), where=b != 0)


def report(cm: np.ndarray, labels: Sequence[str]) -> dict[str, Any]:
    """Precision, recall, f1 and support per class; micro, macro, weighted averages; accuracy."""
    cm = np.asarray(cm, dtype=np.int64)
    if cm.ndim != 2 or cm.shape[0] != cm.shape[1] or cm.shape[0] != len(labels):
        raise ValueError(f"confusion matrix of shape {cm.shape} does not fit {len(labels)} labels")
    if cm.min(initial=0) < 0:
        raise ValueError("confusion matrix has negative counts")
    tp = np.diag(cm).astype(np.float64)
    support = cm.sum(axis=1).astype(np.float64)
    predicted = cm.sum(axis=0).astype(np.float64)
    precision = _div(tp, predicted)
    recall = _div(tp, support)
    f1 = _div(2 * precision * recall, precision + recall)
    total = float(cm.sum())
    out: dict[str, Any] = {}
    for i, name in enumerate(labels):
        out[name] = {
            "precision": float(precision[i]),
            "recall": float(recall[i]),
            "f1": float(f1[i]),
            "support": int(support[i]),
        }
    micro_p = float(_div(tp.sum(), predicted.sum()))
    micro_r = float(_div(tp.sum(), support.sum()))
    out["micro avg"] = {
        "precision": micro_p,
        "recall": micro_r,
        "f1": float(_div(2 * micro_p * micro_r, micro_p + micro_r)),
        "support": int(total),
    }
    out["macro avg"] = {
        "precision": float(precision.mean()),
        "recall": float(recall.mean()),
        "f1": float(f1.mean()),
        "support": int(total),
    }
    w = _div(support, total)
    out["weighted avg"] = {
        "precision": float((precision * w).sum()),
        "recall": float((recall * w).sum()),
        "f1": float((f1 * w).sum()),
        "support": int(total),
    }
    out["accuracy"] = float(_div(tp.sum(), total))
    return out


def report_markdown(rep: dict[str, Any], title: str = "") -> str:
    """Table 2 as a markdown table."""
    lines = [f"### {title}", ""] if title else []
    lines += ["| | precision | recall | f1-score | support |", "|---|---:|---:|---:|---:|"]
    for name, row in rep.items():
        if name == "accuracy":
            continue
        lines.append(
            f"| {name} | {row['precision']:.4f} | {row['recall']:.4f} | {row['f1']:.4f} | "
            f"{row['support']} |"
        )
    lines.append(f"| accuracy | | | {rep['accuracy']:.4f} | {rep['micro avg']['support']} |")
    return "\n".join(lines) + "\n"
