"""Temperature scaling and the expected calibration error, checked by hand."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.training.calibration import (
    expected_calibration_error,
    fit_temperature,
    nll,
    softmax,
)


def test_ece_by_hand() -> None:
    # Two frames at 0.9 (one right), two at 0.6 (both right): bins (0.8, 0.867], (0.533, 0.6].
    probs = np.array([[0.9, 0.05, 0.05], [0.9, 0.05, 0.05], [0.2, 0.6, 0.2], [0.2, 0.6, 0.2]])
    y = np.array([0, 1, 1, 1])
    out = expected_calibration_error(probs, y)
    # 0.5 * |0.5 - 0.9| + 0.5 * |1.0 - 0.6| = 0.4
    assert out["ece"] == pytest.approx(0.4)
    assert out["accuracy"] == 0.75 and out["mean_confidence"] == pytest.approx(0.75)
    assert out["n"] == 4 and out["bins"] == 15
    # One bin: |accuracy - mean confidence| = 0.
    assert expected_calibration_error(probs, y, bins=1)["ece"] == pytest.approx(0.0)


def test_ece_errors() -> None:
    with pytest.raises(ValueError, match=r"need N x K probabilities and N labels"):
        expected_calibration_error(np.zeros((3, 3)), np.zeros(2, np.int64))
    with pytest.raises(ValueError, match=r"bins must be at least 1, got 0"):
        expected_calibration_error(np.zeros((3, 3)), np.zeros(3, np.int64), bins=0)
    with pytest.raises(ValueError, match=r"need N x K logits and N labels"):
        fit_temperature(np.zeros((3, 3)), np.zeros(2, np.int64))


def test_fitted_temperature_recovers_an_overconfident_net() -> None:
    # Labels drawn from softmax(z); the net reports 4 z: the best temperature is 4.
    rng = np.random.default_rng(0)
    z = rng.normal(0.0, 1.5, (20000, 3))
    p = softmax(z)
    y = np.array([rng.choice(3, p=row) for row in p])
    t = fit_temperature(4.0 * z, y)
    assert t == pytest.approx(4.0, rel=0.05)
    assert nll(4.0 * z, y, t) < nll(4.0 * z, y, 1.0)
    before = expected_calibration_error(softmax(4.0 * z), y)["ece"]
    after = expected_calibration_error(softmax(4.0 * z, t), y)["ece"]
    assert after < 0.02 < before


@settings(max_examples=30, deadline=None)
@given(st.floats(0.1, 20.0), st.integers(0, 1000))
def test_temperature_keeps_the_class_order(t: float, seed: int) -> None:
    z = np.random.default_rng(seed).normal(0.0, 3.0, (50, 3))
    np.testing.assert_array_equal(softmax(z, t).argmax(axis=1), z.argmax(axis=1))
    np.testing.assert_allclose(softmax(z, t).sum(axis=1), 1.0)
