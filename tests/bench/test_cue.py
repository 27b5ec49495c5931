"""The "cue" section's scoring on a small proxy set (network alone, cue alone, fused)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vinenav.bench.cue import measure, mirror_agreement
from vinenav.core.types import LABELS, Prediction
from vinenav.datasets.proxy import ProxyConfig, write_proxy


class Always:
    """A classifier that says the same class for every frame."""

    labels = LABELS

    def __init__(self, k: int) -> None:
        self.p = np.eye(3)[k] * 0.9 + 0.1 / 3

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        return self.p


def test_mirror_agreement() -> None:
    # pairs (left, right) and (center, center) mirror; (left, left) does not.
    assert mirror_agreement([0, 2, 1, 1, 0, 0]) == 2 / 3


def test_measure_scores_each_variant(tmp_path: Path) -> None:
    write_proxy(tmp_path, 6, seed=3, config=ProxyConfig(size=(120, 160)))
    r = measure(tmp_path, Always(1), 10.0)
    assert r["n"] == 12
    # "center" for all 12 frames (4 per class): accuracy 1/3, confusion all in column 1.
    assert r["network"]["accuracy"] == 1 / 3
    assert r["network"]["confusion"] == [[0, 4, 0], [0, 4, 0], [0, 4, 0]]
    assert r["network"]["recall"] == {"left": 0.0, "center": 1.0, "right": 0.0}
    assert r["network"]["mirror_agreement"] == 1.0  # centre mirrors to centre
    assert r["network"]["mirror_max_abs_diff"] == 0.0
    for key in ("cue", "fused"):
        assert sum(map(sum, r[key]["confusion"])) == 12
        assert 0.0 <= r[key]["accuracy"] <= 1.0
    assert "bearing_error_median_deg" not in r["network"]  # the network gives no bearing
    assert r["cue"]["bearing_n"] + r["cue"]["no_answer"] == 12


class AlwaysAhead(Always):
    """A heading model that says "center" and the row straight ahead (bearing 0) every frame."""

    def infer(self, rgb: np.ndarray) -> Prediction:
        return Prediction.of(self.predict(rgb), 0.0)


def test_a_heading_model_has_its_bearing_scored_and_fused(tmp_path: Path) -> None:
    from vinenav.bench.cue import _truth

    write_proxy(tmp_path, 6, seed=3, config=ProxyConfig(size=(120, 160)))
    r = measure(tmp_path, AlwaysAhead(1), 10.0)
    # Bearing 0 against the truth -yaw: the error is |yaw| of each frame.
    yaws = [abs(float(row["yaw_deg"])) for row in _truth(tmp_path)]
    assert r["network"]["bearing_n"] == 12
    assert r["network"]["bearing_error_median_deg"] == np.median(yaws)
    # Fused: every frame has the network's bearing, so every frame has a fused one.
    assert r["fused"]["bearing_n"] == 12
