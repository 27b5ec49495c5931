"""The no-row frames the robot would drive on, under either of the backup's gates (hand-worked)."""

from __future__ import annotations

import numpy as np
import pytest

from vinenav.training.evaluate import ood_shares


def test_the_shares_under_both_gates_by_hand() -> None:
    p = np.array(
        [
            [1 / 3, 1 / 3, 1 / 3],  # uniform: top 0.33, adjacent 0.67 -> neither drives
            [0.2, 0.55, 0.25],  # top 0.55, adjacent 0.80 -> neither (0.6, 0.85)
            [0.05, 0.35, 0.6],  # top 0.60 -> the top gate drives; adjacent 0.95 -> drives
            [0.45, 0.45, 0.1],  # top 0.45 -> no; adjacent 0.90 -> drives
        ]
    )
    got = ood_shares(p, min_confidence=0.6, min_adjacent_mass=0.85)
    assert got["n"] == 4
    assert got["share_above_min_confidence"] == 0.25
    assert got["share_above_min_adjacent_mass"] == 0.5
    assert got["mean_confidence"] == pytest.approx((1 / 3 + 0.55 + 0.6 + 0.45) / 4)
    assert got["max_confidence"] == pytest.approx(0.6)
    assert got["mean_adjacent_mass"] == pytest.approx((2 / 3 + 0.8 + 0.95 + 0.9) / 4)
    assert got["max_adjacent_mass"] == pytest.approx(0.95)
    # The adjacent mass is never below the top class: at the same threshold it drives more.
    same = ood_shares(p, min_confidence=0.6, min_adjacent_mass=0.6)
    assert same["share_above_min_adjacent_mass"] == 1.0
