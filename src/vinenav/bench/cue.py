"""The ``vinenav bench`` section "cue": the geometric cue alone, the network alone and the two
fused, on the held-out proxy family (:mod:`vinenav.datasets.proxy`, seed 1, mirrored pairs),
plus the cue's time per frame.

Per variant: accuracy, per-class recall, confusion (rows true, columns predicted, LABELS
order), and the bearing error median against the truth (bearing = -yaw, REP 103) where the
variant gives a bearing. The cue gets each frame's true focal length (it is camera-agnostic
given the intrinsics); the network gets nothing but the image.
"""

from __future__ import annotations

import csv
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.core.types import LABELS, HeadingClassifier
from vinenav.core.vanishing import RowDirection, estimate, fuse

PAIRS, QUICK_PAIRS, SEED = 300, 30, 1


def _truth(root: Path) -> list[dict[str, str]]:
    with (root / "truth.csv").open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _scores(y: list[int], pred: list[int]) -> dict[str, Any]:
    cm = np.zeros((len(LABELS), len(LABELS)), int)
    for t, p in zip(y, pred, strict=True):
        cm[t, p] += 1
    rows = cm.sum(axis=1)
    return {
        "accuracy": float(np.trace(cm) / max(1, cm.sum())),
        "recall": {
            lab: float(cm[i, i] / rows[i]) if rows[i] else None for i, lab in enumerate(LABELS)
        },
        "confusion": cm.tolist(),
    }


def measure(root: Path, classifier: Any | None, boundary_deg: float) -> dict[str, Any]:
    """The three variants on the proxy set in ``root`` (truth.csv beside the manifest)."""
    from vinenav.core.vanishing import VanishingConfig
    from vinenav.datasets.proxy import truth_label
    from vinenav.training.data import read_rgb

    config = VanishingConfig(boundary_deg=boundary_deg)
    rows = _truth(root)
    y: list[int] = []
    preds: dict[str, list[int]] = {"network": [], "cue": [], "fused": []}
    errors: dict[str, list[float]] = {"network": [], "cue": [], "fused": []}
    cue_none = 0
    net_probs: list[np.ndarray] = []
    for row in rows:
        rgb = read_rgb(root / row["path"])
        h, w = rgb.shape[:2]
        yaw = float(row["yaw_deg"])
        y.append(LABELS.index(truth_label(yaw, boundary_deg)))
        fx = (w / 2) / math.tan(math.radians(float(row["hfov_deg"])) / 2)
        cue: RowDirection | None = estimate(rgb, fx, (w - 1) / 2, (h - 1) / 2, config)
        net, net_bearing = None, None
        if classifier is not None:
            # A heading model's bearing too (infer), as the planner fuses it.
            if isinstance(classifier, HeadingClassifier):
                said = classifier.infer(rgb)
                net, net_bearing = np.asarray(said.probabilities, np.float64), said.bearing_rad
            else:
                net = np.asarray(classifier.predict(rgb), np.float64)
            preds["network"].append(int(np.argmax(net)))
            net_probs.append(net)
            if net_bearing is not None:
                errors["network"].append(abs(math.degrees(net_bearing) + yaw))
        alone = fuse(None, cue, config=config)
        if alone is None:
            cue_none += 1
            preds["cue"].append(LABELS.index("center"))  # no answer counts as the default guess
        else:
            preds["cue"].append(int(np.argmax(alone.probabilities)))
            if alone.bearing_rad is not None:
                errors["cue"].append(abs(math.degrees(alone.bearing_rad) + yaw))
        both = fuse(net, cue, net_bearing_rad=net_bearing, config=config)
        if both is not None:
            preds["fused"].append(int(np.argmax(both.probabilities)))
            if both.bearing_rad is not None:
                errors["fused"].append(abs(math.degrees(both.bearing_rad) + yaw))
    out: dict[str, Any] = {"n": len(y), "boundary_deg": boundary_deg}
    for name, pred in preds.items():
        if len(pred) != len(y):
            continue
        entry = _scores(y, pred)
        if errors.get(name):
            entry["bearing_error_median_deg"] = float(np.median(errors[name]))
            entry["bearing_n"] = len(errors[name])
        out[name] = entry
    out["cue"]["no_answer"] = cue_none
    for name in ("network", "cue", "fused"):
        if name in out:
            out[name]["mirror_agreement"] = mirror_agreement(preds[name])
    if net_probs:
        p = np.asarray(net_probs)
        # Frames come in (as drawn, mirrored) pairs: a symmetric model gives p_b = p_a reversed.
        out["network"]["mirror_max_abs_diff"] = float(np.abs(p[1::2] - p[0::2, ::-1]).max())
    return out


def mirror_agreement(pred: list[int]) -> float:
    """Share of (frame, mirror) pairs whose predictions mirror each other (left <-> right)."""
    swap = {0: 2, 1: 1, 2: 0}
    pairs = list(zip(pred[0::2], pred[1::2], strict=True))
    return sum(1 for a, b in pairs if swap[a] == b) / max(1, len(pairs))


def time_cue(repeats: int) -> dict[str, float]:
    """Median ms per frame (wall, thread CPU) of :func:`estimate` at 640x480 and 320x240
    (a proxy frame) on one OpenCV thread."""
    import cv2

    from vinenav.datasets.proxy import ProxyScene, render

    cv2.setNumThreads(1)

    import functools

    from vinenav.bench.timing import time_ms

    out = {}
    for h, w in ((480, 640), (240, 320)):
        rgb = render(ProxyScene(yaw_deg=12.0, seed=5), (h, w))
        fx = (w / 2) / math.tan(math.radians(60.0) / 2)
        t = time_ms(functools.partial(estimate, rgb, fx, (w - 1) / 2, (h - 1) / 2), repeats)
        out[f"cue_ms_{w}x{h}"] = round(t["median_ms"], 3)
        out[f"cue_cpu_ms_{w}x{h}"] = round(t["cpu_median_ms"], 3)
    return out


def bench_cue(quick: bool = False) -> dict[str, Any]:
    from vinenav.cnn.runtime import load_classifier
    from vinenav.datasets.proxy import ProxyConfig, write_proxy

    pairs = QUICK_PAIRS if quick else PAIRS
    config = ProxyConfig()
    with tempfile.TemporaryDirectory(prefix="vinenav-cue-") as tmp:
        write_proxy(tmp, pairs, SEED, config)
        result = measure(Path(tmp), load_classifier("default"), config.boundary_deg)
    result |= {"pairs": pairs, "seed": SEED, "model": "default"}
    result |= time_cue(20 if quick else 200)
    return result
