"""Evaluation: the paper's Table 2 and a confusion matrix for a torch checkpoint or an
ONNX model (through the runtime's OnnxClassifier, so int8/fp16 models are measured by the
code that runs them on the robot)."""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from vinenav.core.types import LABELS
from vinenav.datasets.layout import is_ood
from vinenav.errors import DatasetError, ModelError
from vinenav.io.outputs import write_text
from vinenav.training.calibration import expected_calibration_error
from vinenav.training.data import load_split, read_rgb
from vinenav.training.metrics import confusion_matrix, report, report_markdown


class Predictor(Protocol):
    name: str

    def predict_batch(self, rgbs: Sequence[np.ndarray]) -> np.ndarray: ...


class TorchPredictor:
    """A checkpoint's model on the CPU, fed by the shared preprocessing."""

    def __init__(
        self, path: str | Path, threads: int = 0, mirror_average: bool | None = None
    ) -> None:
        import torch

        from vinenav.training.models import load_checkpoint

        if threads:
            torch.set_num_threads(threads)
        self.ck = load_checkpoint(path)
        if mirror_average is not None:
            self.ck.model.mirror_average = mirror_average
        # Channels-last runs depthwise convolutions several times faster on CPUs.
        self.ck.model.to(memory_format=torch.channels_last)
        mirrored = ", mirror-averaged" if self.ck.model.mirror_average else ""
        self.name = f"{self.ck.arch} (torch, {path}{mirrored})"

    def predict_batch(self, rgbs: Sequence[np.ndarray]) -> np.ndarray:
        import torch

        from vinenav.cnn.preprocess import preprocess

        ck = self.ck
        x = np.concatenate([preprocess(r, ck.input_size, ck.mean, ck.std) for r in rgbs])
        t = torch.from_numpy(x).contiguous(memory_format=torch.channels_last)
        with torch.inference_mode():
            p = torch.softmax(ck.model(t), dim=1).numpy()
        if ck.model.heading_bins:  # yaw bins: a class's probability is the sum over its bins
            from vinenav.training.heading import HeadingBins

            groups = HeadingBins.from_training(ck.training).groups()
            p = np.stack([p[:, g].sum(axis=1) for g in groups], axis=1)
        return p


class OnnxPredictor:
    def __init__(self, path: str | Path, threads: int = 1) -> None:
        from vinenav.cnn.runtime import OnnxClassifier

        self.clf = OnnxClassifier(path, threads=max(1, threads))
        self.name = f"{path} (onnx, {self.clf.precision})"

    def predict_batch(self, rgbs: Sequence[np.ndarray]) -> np.ndarray:
        return self.clf.predict_batch(list(rgbs))


def load_predictor(
    model: str | Path, threads: int = 0, mirror_average: bool | None = None
) -> Predictor:
    """ONNX for .onnx files and ``default`` (the bundled model), else a torch checkpoint
    (``mirror_average``: override its flag; an ONNX model's averaging is in its graph and
    cannot be changed)."""
    from vinenav.cnn.runtime import resolve_model

    path = resolve_model(model)
    if path is None:
        raise ModelError(f"model {str(model)!r}: nothing to evaluate (name 'default' or a path)")
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such model (a path, or 'default' for the bundled one)")
    if path.suffix == ".onnx":
        if mirror_average is not None:
            raise ModelError(f"{path}: mirror averaging of an ONNX model is fixed at export")
        return OnnxPredictor(path, threads or 1)
    return TorchPredictor(path, threads, mirror_average)


def predict_split(
    predictor: Predictor, data: str | Path, split: str, batch: int = 32, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """True labels, predicted probabilities and domains of one split's row frames (its
    out-of-distribution frames are measured by :func:`ood_report`)."""
    from tqdm import tqdm

    samples = [s for s in load_split(data, split, seed) if not is_ood(s)]
    if not samples:
        raise DatasetError(f"{data}: no samples in split {split!r}")
    y = np.array([LABELS.index(s.label) for s in samples])
    probs = []
    for i in tqdm(range(0, len(samples), batch), desc=f"evaluate {split}", unit="batch"):
        chunk = samples[i : i + batch]
        probs.append(predictor.predict_batch([read_rgb(Path(data) / s.path) for s in chunk]))
    return y, np.concatenate(probs), [s.domain for s in samples]


def ood_shares(
    probabilities: np.ndarray, min_confidence: float, min_adjacent_mass: float
) -> dict[str, Any]:
    """How many of these no-row frames (N x 3 probabilities) the robot would drive on: the top
    class reaching ``min_confidence`` (``cnn.gate`` top, and the class commands), or the
    adjacent classes' mass reaching ``min_adjacent_mass`` (``cnn.gate`` adjacent,
    :func:`vinenav.core.backup.adjacent_mass`); the mean and largest of both figures."""
    p = np.asarray(probabilities, np.float64).reshape(-1, len(LABELS))
    top = p.max(axis=1)
    mass = np.maximum(p[:, 0] + p[:, 1], p[:, 1] + p[:, 2])
    return {
        "n": int(top.size),
        "share_above_min_confidence": float(np.mean(top >= min_confidence)),
        "mean_confidence": float(top.mean()),
        "max_confidence": float(top.max()),
        "share_above_min_adjacent_mass": float(np.mean(mass >= min_adjacent_mass)),
        "mean_adjacent_mass": float(mass.mean()),
        "max_adjacent_mass": float(mass.max()),
    }


def ood_report(
    predictor: Predictor,
    data: str | Path,
    split: str,
    min_confidence: float,
    batch: int = 32,
    seed: int = 0,
    min_adjacent_mass: float | None = None,
) -> dict[str, Any] | None:
    """On the split's out-of-distribution frames (no row in view): the share the robot would
    drive on under either gate (:func:`ood_shares`; the lower the better), per OOD domain
    too. ``min_adjacent_mass`` None: the settings' ``cnn.min_adjacent_mass``. None without
    any such frame."""
    samples = [s for s in load_split(data, split, seed) if is_ood(s)]
    if not samples:
        return None
    if min_adjacent_mass is None:
        from vinenav.core.settings import CnnControlConfig

        min_adjacent_mass = CnnControlConfig().min_adjacent_mass
    probs = []
    for i in range(0, len(samples), batch):
        chunk = samples[i : i + batch]
        probs.append(predictor.predict_batch([read_rgb(Path(data) / s.path) for s in chunk]))
    p = np.concatenate(probs)
    domains = np.array([s.domain or "-" for s in samples])
    return {
        "min_confidence": float(min_confidence),
        "min_adjacent_mass": float(min_adjacent_mass),
        **ood_shares(p, min_confidence, min_adjacent_mass),
        "per_domain": {
            d: ood_shares(p[domains == d], min_confidence, min_adjacent_mass)
            for d in sorted(set(domains.tolist()))
        },
    }


def evaluate(
    model: str | Path,
    data: str | Path,
    split: str = "test",
    out: str | Path | None = None,
    threads: int = 0,
    mirror_average: bool | None = None,
    min_confidence: float | None = None,
) -> dict[str, Any]:
    """Table 2 for ``model`` on ``data``'s ``split``; writes report.json/.md and
    confusion.png into ``out`` when given. Out-of-distribution frames in the split are left
    out of the table and reported under ``ood`` (:func:`ood_report`, at ``min_confidence``,
    by default the settings' ``cnn.min_confidence``)."""
    predictor = load_predictor(model, threads, mirror_average)
    y, probs, domains = predict_split(predictor, data, split)
    pred = probs.argmax(axis=1)
    cm = confusion_matrix(y, pred, len(LABELS))
    result: dict[str, Any] = {
        "model": str(model),
        "predictor": predictor.name,
        "data": str(data),
        "split": split,
        "n": int(len(y)),
        "labels": list(LABELS),
        "confusion": cm.tolist(),
        "report": report(cm, LABELS),
        "per_domain": per_domain_accuracy(y, pred, domains),
        "calibration": expected_calibration_error(probs, y),
    }
    if min_confidence is None:
        from vinenav.core.settings import CnnControlConfig

        min_confidence = CnnControlConfig().min_confidence
    ood = ood_report(predictor, data, split, min_confidence)
    if ood is not None:
        result["ood"] = ood
    if isinstance(predictor, OnnxPredictor):
        # Mirror symmetry and the single pass's left/right bias on the same frames.
        from vinenav.training.symmetry import symmetry_report

        clf = predictor.clf
        samples = [s for s in load_split(data, split, 0) if not is_ood(s)]
        x = np.concatenate([clf.preprocess(read_rgb(Path(data) / s.path)) for s in samples])
        result["symmetry"] = symmetry_report(clf.path, x)
        if clf.has_heading:
            result["heading"] = heading_errors(clf, data, samples)
    if out is not None:
        write_outputs(result, Path(out))
    return result


def heading_errors(clf: Any, data: str | Path, samples: Sequence[Any]) -> dict[str, Any]:
    """|predicted row bearing - true bearing| in deg over the samples with a yaw_deg
    (REP 103: the true bearing is -yaw), median, 90th percentile and mean."""
    import math

    errs = []
    for s in samples:
        if s.yaw_deg is None:
            continue
        pred = clf.infer(read_rgb(Path(data) / s.path))
        errs.append(abs(math.degrees(pred.bearing_rad) + float(s.yaw_deg)))
    if not errs:
        return {"n": 0}
    e = np.asarray(errs)
    return {
        "n": int(e.size),
        "median_abs_error_deg": float(np.median(e)),
        "p90_abs_error_deg": float(np.percentile(e, 90)),
        "mean_abs_error_deg": float(e.mean()),
    }


def per_domain_accuracy(y: np.ndarray, pred: np.ndarray, domains: Sequence[str]) -> dict[str, Any]:
    hits: dict[str, list[bool]] = defaultdict(list)
    for t, p, d in zip(y, pred, domains, strict=True):
        hits[d or "-"].append(bool(t == p))
    return {d: {"accuracy": float(np.mean(h)), "n": len(h)} for d, h in sorted(hits.items())}


def markdown(result: dict[str, Any]) -> str:
    title = f"{result['model']} on {result['data']} ({result['split']}, n={result['n']})"
    md = report_markdown(result["report"], title)
    if len(result["per_domain"]) > 1:
        md += "\n| domain | accuracy | n |\n|---|---:|---:|\n"
        for d, row in result["per_domain"].items():
            md += f"| {d} | {row['accuracy']:.4f} | {row['n']} |\n"
    if "ood" in result:
        o = result["ood"]
        md += (
            f"\nOut-of-distribution frames: {o['n']}, top probability >= "
            f"{o['min_confidence']:g} on {o['share_above_min_confidence']:.1%} "
            f"(mean {o['mean_confidence']:.3f}); adjacent classes' mass >= "
            f"{o['min_adjacent_mass']:g} on {o['share_above_min_adjacent_mass']:.1%}\n"
        )
    return md


def write_outputs(result: dict[str, Any], out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    # Temporary names, then renames (vinenav.io.outputs); `vinenav evaluate` claimed them.
    write_text(out / "report.json", json.dumps(result, indent=2), overwrite=True)
    write_text(out / "report.md", markdown(result), overwrite=True)
    plot_confusion(np.asarray(result["confusion"]), LABELS, out / "confusion.png", result["split"])


def plot_confusion(cm: np.ndarray, labels: Sequence[str], path: Path, title: str = "") -> None:
    from vinenav.viz.figure import figure

    rows = cm.sum(axis=1, keepdims=True)
    share = np.divide(cm, rows, out=np.zeros(cm.shape), where=rows != 0)
    with figure(path, figsize=(4.2, 3.8)) as (_, ax):
        ax.imshow(share, cmap="Blues", vmin=0, vmax=1)
        for i in range(cm.shape[0]):
            for j in range(cm.shape[1]):
                colour = "white" if share[i, j] > 0.5 else "black"
                text = f"{cm[i, j]}\n{share[i, j]:.1%}"
                ax.text(j, i, text, ha="center", va="center", color=colour)
        ax.set_xticks(range(len(labels)), labels)
        ax.set_yticks(range(len(labels)), labels)
        ax.set(
            xlabel="predicted",
            ylabel="true",
            title=f"confusion ({title})" if title else "confusion",
        )
