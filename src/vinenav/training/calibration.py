"""Calibrated confidence: temperature scaling and the expected calibration error (numpy).

Temperature scaling (Guo et al. 2017) divides the logits by one T > 0 fitted to minimise the
negative log-likelihood on held-out frames: the class order (so accuracy) is unchanged and
the top probability becomes a probability of being right. The exporter fits T on the data
set's validation split and stores it in the sidecar; the runtime divides by it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Bins of the expected calibration error (equal-width on the top probability).
ECE_BINS = 15
#: The temperature search range (log-spaced grid, then golden-section refinement).
T_RANGE: tuple[float, float] = (0.05, 50.0)


def softmax(logits: np.ndarray, temperature: float = 1.0) -> np.ndarray:
    z = np.asarray(logits, dtype=np.float64) / float(temperature)
    z = np.exp(z - z.max(axis=1, keepdims=True))
    return z / z.sum(axis=1, keepdims=True)


def nll(logits: np.ndarray, y: np.ndarray, temperature: float = 1.0) -> float:
    """Mean negative log-likelihood of the true classes ``y`` at ``temperature``."""
    z = np.asarray(logits, dtype=np.float64) / float(temperature)
    m = z.max(axis=1, keepdims=True)
    log_z = (m + np.log(np.exp(z - m).sum(axis=1, keepdims=True)))[:, 0]
    return float(np.mean(log_z - z[np.arange(z.shape[0]), np.asarray(y, np.int64)]))


def fit_temperature(logits: np.ndarray, y: np.ndarray) -> float:
    """The T in :data:`T_RANGE` with the least NLL of ``y`` (the NLL is unimodal in log T)."""
    logits = np.asarray(logits, dtype=np.float64)
    y = np.asarray(y, dtype=np.int64)
    if logits.ndim != 2 or logits.shape[0] != y.shape[0] or logits.shape[0] < 1:
        raise ValueError(f"need N x K logits and N labels, got {logits.shape} and {y.shape}")
    lo, hi = np.log(T_RANGE[0]), np.log(T_RANGE[1])
    grid = np.linspace(lo, hi, 61)
    losses = [nll(logits, y, float(np.exp(g))) for g in grid]
    k = int(np.argmin(losses))
    a, b = grid[max(0, k - 1)], grid[min(len(grid) - 1, k + 1)]
    ratio = (np.sqrt(5.0) - 1.0) / 2.0
    for _ in range(40):
        c, d = b - ratio * (b - a), a + ratio * (b - a)
        if nll(logits, y, float(np.exp(c))) <= nll(logits, y, float(np.exp(d))):
            b = d
        else:
            a = c
    return float(np.exp((a + b) / 2.0))


def expected_calibration_error(
    probs: np.ndarray, y: np.ndarray, bins: int = ECE_BINS
) -> dict[str, Any]:
    """ECE: the share-weighted mean |accuracy - mean confidence| over equal-width bins of
    the top probability; with the overall accuracy and mean confidence."""
    probs = np.asarray(probs, dtype=np.float64)
    y = np.asarray(y, dtype=np.int64)
    if probs.ndim != 2 or probs.shape[0] != y.shape[0]:
        raise ValueError(f"need N x K probabilities and N labels, got {probs.shape}, {y.shape}")
    if bins < 1:
        raise ValueError(f"bins must be at least 1, got {bins}")
    n = probs.shape[0]
    if n == 0:
        return {"ece": 0.0, "bins": bins, "n": 0, "accuracy": 0.0, "mean_confidence": 0.0}
    conf = probs.max(axis=1)
    hit = (probs.argmax(axis=1) == y).astype(np.float64)
    # Bin k holds confidences in (k/bins, (k+1)/bins]; 1/K..1 is all a top probability takes.
    idx = np.clip(np.ceil(conf * bins).astype(np.int64) - 1, 0, bins - 1)
    ece = 0.0
    for k in range(bins):
        sel = idx == k
        if sel.any():
            ece += sel.sum() / n * abs(hit[sel].mean() - conf[sel].mean())
    return {
        "ece": float(ece),
        "bins": bins,
        "n": int(n),
        "accuracy": float(hit.mean()),
        "mean_confidence": float(conf.mean()),
    }
