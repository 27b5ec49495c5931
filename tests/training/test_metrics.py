"""Table 2 metrics on a confusion matrix worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vinenav.training.metrics import confusion_matrix, report, report_markdown

LABELS = ("left", "center", "right")
# rows = truth, columns = prediction
CM = np.array([[8, 2, 0], [1, 6, 3], [0, 0, 10]])


def test_report_by_hand() -> None:
    r = report(CM, LABELS)
    # left: tp 8, predicted 9, support 10 -> p 8/9, r 0.8, f1 2*(8/9*0.8)/(8/9+0.8) = 16/19
    assert r["left"]["precision"] == pytest.approx(8 / 9)
    assert r["left"]["recall"] == pytest.approx(0.8)
    assert r["left"]["f1"] == pytest.approx(16 / 19)
    # center: tp 6, predicted 8, support 10 -> p 0.75, r 0.6, f1 0.9/1.35 = 2/3
    assert r["center"]["precision"] == pytest.approx(0.75)
    assert r["center"]["recall"] == pytest.approx(0.6)
    assert r["center"]["f1"] == pytest.approx(2 / 3)
    # right: tp 10, predicted 13, support 10 -> p 10/13, r 1, f1 20/23
    assert r["right"]["precision"] == pytest.approx(10 / 13)
    assert r["right"]["f1"] == pytest.approx(20 / 23)
    assert r["accuracy"] == pytest.approx(24 / 30)
    assert r["micro avg"]["f1"] == pytest.approx(0.8)
    assert r["macro avg"]["precision"] == pytest.approx((8 / 9 + 0.75 + 10 / 13) / 3)
    assert r["macro avg"]["f1"] == pytest.approx((16 / 19 + 2 / 3 + 20 / 23) / 3)
    # equal supports: weighted = macro
    assert r["weighted avg"]["recall"] == pytest.approx(0.8)
    assert r["right"]["support"] == 10


def test_class_never_predicted_has_zero_precision_not_nan() -> None:
    r = report(np.array([[2, 0], [1, 0]]), ("a", "b"))
    assert r["b"] == {"precision": 0.0, "recall": 0.0, "f1": 0.0, "support": 1}
    assert r["weighted avg"]["recall"] == pytest.approx(2 / 3)


def test_confusion_matrix_counts() -> None:
    cm = confusion_matrix([0, 0, 1, 2, 2, 2], [0, 1, 1, 2, 2, 0], 3)
    assert cm.tolist() == [[1, 1, 0], [0, 1, 0], [1, 0, 2]]


def test_errors() -> None:
    with pytest.raises(ValueError, match="1-D of one length"):
        confusion_matrix([0, 1], [0], 3)
    with pytest.raises(ValueError, match="y_pred has a class outside 0..2"):
        confusion_matrix([0], [3], 3)
    with pytest.raises(ValueError, match="does not fit 3 labels"):
        report(np.eye(2, dtype=int), LABELS)
    with pytest.raises(ValueError, match="negative counts"):
        report(-np.eye(3, dtype=int), LABELS)


def test_markdown_table() -> None:
    md = report_markdown(report(CM, LABELS), "test")
    assert md.startswith("### test\n\n| | precision | recall | f1-score | support |")
    assert "| left | 0.8889 | 0.8000 | 0.8421 | 10 |" in md
    assert "| accuracy | | | 0.8000 | 30 |" in md


@given(st.lists(st.tuples(st.integers(0, 2), st.integers(0, 2)), min_size=1, max_size=60))
def test_accuracy_equals_micro_f1_and_relabelling_is_symmetric(
    pairs: list[tuple[int, int]],
) -> None:
    t, p = zip(*pairs, strict=True)
    r = report(confusion_matrix(t, p, 3), LABELS)
    assert r["accuracy"] == pytest.approx(r["micro avg"]["f1"])
    # Swapping classes 0 and 2 in truth and prediction swaps their rows of the report.
    swap = {0: 2, 1: 1, 2: 0}
    s = report(confusion_matrix([swap[v] for v in t], [swap[v] for v in p], 3), LABELS)
    assert s["left"] == pytest.approx(r["right"])
    assert s["macro avg"] == pytest.approx(r["macro avg"])
