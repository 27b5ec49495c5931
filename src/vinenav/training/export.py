"""PyTorch -> ONNX export with a parity check against ONNX Runtime.

The exported graph takes N x 3 x H x W float32 (N dynamic) and returns N x 3 logits;
the sidecar next to it carries preprocessing, provenance and the measured parity.
"""

from __future__ import annotations

import io
import logging
import warnings
from collections.abc import Mapping, Sequence
from contextlib import redirect_stdout
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from vinenav.cnn.preprocess import IMAGENET_MEAN, IMAGENET_STD
from vinenav.cnn.runtime import onnx_logits
from vinenav.cnn.sidecar import Sidecar, read_sidecar, write_sidecar
from vinenav.core.types import LABELS
from vinenav.errors import ExportError
from vinenav.io.outputs import atomic_output, write_text

log = logging.getLogger(__name__)

DEFAULT_OPSET = 17
#: fp32 ONNX Runtime vs torch: both are float32 CPU kernels, so only summation order differs;
#: absolute for logits within +-1, relative to the largest logit beyond.
FP32_TOLERANCE = 1e-4
INPUT_NAME = "input"
OUTPUT_NAME = "logits"


def random_inputs(input_size: tuple[int, int], n: int = 4, seed: int = 0) -> np.ndarray:
    """Standard-normal N x 3 x H x W inputs: the range of normalised images."""
    rng = np.random.default_rng(seed)
    return rng.standard_normal((n, 3, int(input_size[0]), int(input_size[1]))).astype(np.float32)


def torch_logits(model: nn.Module, x: np.ndarray) -> np.ndarray:
    """The model's (first) output for a preprocessed batch (eval mode, no grad)."""
    model.eval()
    with torch.inference_mode():
        out = model(torch.from_numpy(np.ascontiguousarray(x)))
        if isinstance(out, (tuple, list)):  # classes and bearing: the classes
            out = out[0]
        return out.float().numpy()


def compare_logits(reference: np.ndarray, other: np.ndarray) -> dict[str, float]:
    """Maximum absolute difference and the share of samples with the same top class."""
    if reference.shape != other.shape:
        raise ExportError(f"output shapes differ: {reference.shape} vs {other.shape}")
    diff = float(np.max(np.abs(reference.astype(np.float64) - other.astype(np.float64))))
    agree = float(np.mean(reference.argmax(axis=1) == other.argmax(axis=1)))
    return {"max_abs_diff": diff, "class_agreement": agree, "n": int(reference.shape[0])}


def export_onnx(
    model: nn.Module,
    out_path: str | Path,
    input_size: tuple[int, int],
    sidecar: Mapping[str, Any],
    opset: int = DEFAULT_OPSET,
    parity_inputs: np.ndarray | None = None,
    tolerance: float = FP32_TOLERANCE,
    extra_outputs: Sequence[str] = (),
) -> Sidecar:
    """Export ``model`` to ``out_path`` (fp32), check it against torch, write the sidecar.

    ``sidecar`` supplies arch, mean, std, training, data_hash...; labels, input_size,
    precision and parity are set here. Returns the sidecar as written. Raises
    :class:`ExportError` (and leaves no model behind) when the max abs logit difference
    exceeds ``tolerance`` x max(1, largest |logit|). ``extra_outputs`` names the graph's
    outputs after the logits (a heading model's ``row_bearing_rad``).
    """
    out_path = Path(out_path)
    if out_path.suffix != ".onnx":
        raise ExportError(f"{out_path}: the output must be an .onnx file")
    h, w = int(input_size[0]), int(input_size[1])
    if h < 1 or w < 1:
        raise ExportError(f"input size must be positive, got {h}x{w}")
    out_path.parent.mkdir(parents=True, exist_ok=True)
    model = model.cpu().eval()
    dummy = torch.zeros(1, 3, h, w)
    # Exported and checked under a temporary name, renamed into place only once it passed
    # (the output rule, vinenav.io.outputs; `vinenav export` claimed the path).
    with atomic_output(out_path, overwrite=True) as temporary:
        with warnings.catch_warnings(), redirect_stdout(io.StringIO()):
            warnings.simplefilter("ignore")
            # The TorchScript exporter writes one self-contained file (no external data)
            # whose ops every ONNX Runtime quantiser and provider knows.
            torch.onnx.export(
                model,
                (dummy,),
                str(temporary),
                input_names=[INPUT_NAME],
                output_names=[OUTPUT_NAME, *extra_outputs],
                dynamic_axes={
                    INPUT_NAME: {0: "N"},
                    **{o: {0: "N"} for o in (OUTPUT_NAME, *extra_outputs)},
                },
                opset_version=opset,
                do_constant_folding=True,
                dynamo=False,
            )
        x = random_inputs((h, w)) if parity_inputs is None else parity_inputs.astype(np.float32)
        if x.ndim != 4 or x.shape[1:] != (3, h, w):
            raise ExportError(f"parity inputs must be N x 3 x {h} x {w}, got {x.shape}")
        ref = torch_logits(model, x)
        parity = compare_logits(ref, onnx_logits(temporary, x))
        # fp32 rounding grows with the logits' size (a confident trained net reaches
        # hundreds), so the bound is relative to it, and absolute for logits up to 1.
        scale = max(1.0, float(np.max(np.abs(ref))))
        bound = tolerance * scale
        parity["logit_scale"] = scale
        parity["max_rel_diff"] = parity["max_abs_diff"] / scale
        if not parity["max_abs_diff"] <= bound:
            raise ExportError(
                f"{out_path}: ONNX Runtime logits differ from torch by "
                f"{parity['max_abs_diff']:.3g} (> {tolerance:g} x logit scale {scale:.3g}); "
                "export removed"
            )
    data: dict[str, Any] = {
        "mean": list(IMAGENET_MEAN),
        "std": list(IMAGENET_STD),
        "pruned_ratio": 0.0,
        **dict(sidecar),
        "labels": list(LABELS),
        "input_size": [h, w],
        "precision": "fp32",
        "parity": {**parity, "reference": "torch fp32", "tolerance": bound},
        "opset": opset,
    }
    write_sidecar(out_path, data)
    return read_sidecar(out_path)


def _variant_row(path: Path, side: Sidecar, macs: int | None) -> dict[str, Any]:
    parity = side.parity
    return {
        "file": str(path),
        "precision": side.precision,
        "pruned_ratio": side.pruned_ratio,
        "size_mb": path.stat().st_size / 1e6,
        "max_abs_diff": parity.max_abs_diff if parity else None,
        "class_agreement": parity.class_agreement if parity else None,
        "parity_reference": parity.reference if parity else None,
        "macs": macs,
    }


def export_checkpoint(
    checkpoint: str | Path,
    out_dir: str | Path,
    fp16: bool = False,
    int8: bool = False,
    calib: int = 100,
    prune: Sequence[float] = (),
    data: str | Path | None = None,
    name: str = "model",
    check: int = 64,
    finetune_steps: int = 100,
    finetune_freeze: int = 0,
    calib_method: str = "minmax",
    opset: int = DEFAULT_OPSET,
    progress: bool = True,
    mirror_average: bool | None = None,
    temperature: bool = True,
    calib_split: str = "val",
) -> dict[str, Any]:
    """Every requested artefact of a trained checkpoint, each with its sidecar.

    With a data set and ``temperature`` on, each variant's sidecar gets the temperature fitted
    on ``calib_split`` (held out from training), and the summary its expected calibration
    error before and after (:func:`calibrate_variants`).

    ``mirror_average`` (None: as the checkpoint says) exports models that average each
    frame's logits with its mirror image's, left and right swapped (see VineNet).

    Writes ``NAME.onnx`` (fp32) and, as asked, ``NAME_fp16``, ``NAME_int8`` and per
    pruning ratio R ``NAME_prunedRR`` (+ ``_int8``), plus ``export.json`` (the summary,
    also returned). Agreement checks use ``check`` validation images of the data set
    (random inputs without one); INT8 calibration uses ``calib`` training images. Pruned
    models get their batch-norm statistics re-estimated and ``finetune_steps`` steps
    (``finetune_freeze``: trunk stages kept fixed), see :func:`prune.fine_tune`.
    """
    import copy
    import json

    from vinenav.training.data import Augment
    from vinenav.training.models import load_checkpoint
    from vinenav.training.prune import count_macs_params, fine_tune, prune_channels
    from vinenav.training.quantize import convert_fp16, load_images, quantize_int8

    ck = load_checkpoint(checkpoint)
    if mirror_average is not None:
        ck.model.mirror_average = mirror_average
    heading = bool(ck.training.get("heading", False))
    if heading and prune:
        raise ExportError("pruning a heading model is not supported: export it unpruned")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    size = ck.input_size
    mean, std = list(ck.mean), list(ck.std)
    seed = int(ck.training.get("seed", 0) or 0)
    data_dir = data if data is not None else (ck.training.get("data") or None)
    if data_dir is not None and not (Path(data_dir) / "manifest.csv").is_file():
        raise ExportError(f"{data_dir}: not a vinenav data set (no manifest.csv)")
    if data_dir is None and (int8 or (prune and finetune_steps > 0)):
        raise ExportError(
            "INT8 calibration and the pruning fine-tune need training images: pass --data DIR"
        )
    if data_dir is not None:
        try:
            check_x, _ = load_images(data_dir, "val", check, size, mean, std, seed)
        except ValueError:
            check_x, _ = load_images(data_dir, "test", check, size, mean, std, seed)
    else:
        check_x = random_inputs(size, n=max(4, min(check, 16)), seed=seed)
    calib_x = None
    if int8 and data_dir is not None:
        calib_x = load_images(data_dir, "train", calib, size, mean, std, seed)[0]
    base: dict[str, Any] = {
        "arch": ck.arch,
        "mean": mean,
        "std": std,
        "training": ck.training,
        "data_hash": ck.data_hash,
        "mirror_average": bool(ck.model.mirror_average),
    }
    net: nn.Module = ck.model
    extra: tuple[str, ...] = ()
    if heading:
        from vinenav.training.heading import BEARING_OUTPUT, ClassesAndBearing, HeadingBins

        net = ClassesAndBearing(ck.model, HeadingBins.from_training(ck.training)).eval()
        extra = (BEARING_OUTPUT,)
        base["bearing_output"] = BEARING_OUTPUT
    rows: list[dict[str, Any]] = []

    def say(msg: str) -> None:
        if progress:
            log.info(msg)

    macs, _ = count_macs_params(ck.model, size)
    fp32_path = out / f"{name}.onnx"
    say(f"{ck.arch} {size[0]}x{size[1]} -> {fp32_path}")
    side = export_onnx(
        net,
        fp32_path,
        size,
        {**base, "metrics": ck.metrics},
        opset,
        parity_inputs=check_x,
        extra_outputs=extra,
    )
    rows.append(_variant_row(fp32_path, side, macs))
    if fp16:
        path = out / f"{name}_fp16.onnx"
        say(f"fp16 -> {path}")
        rows.append(_variant_row(path, convert_fp16(fp32_path, path, check_x), macs))
    if calib_x is not None:
        path = out / f"{name}_int8.onnx"
        say(f"int8 (calibration: {calib_x.shape[0]} training images) -> {path}")
        side = quantize_int8(fp32_path, path, calib_x, check_x, method=calib_method)
        rows.append(_variant_row(path, side, macs))
    for ratio in prune:
        model = copy.deepcopy(ck.model)
        info = prune_channels(model, ratio, size)
        say(
            f"pruned {ratio:.0%} of the channels: MACs {info['macs_before'] / 1e6:.0f}M -> "
            f"{info['macs_after'] / 1e6:.0f}M ({info['macs_reduction']:.1%} fewer)"
        )
        if data_dir is not None:
            info["fine_tune"] = fine_tune(
                model,
                data_dir,
                size,
                mean,
                std,
                steps=finetune_steps,
                seed=seed,
                progress=progress,
                freeze=finetune_freeze,
                augment=Augment.from_training(ck.training),
            )
        tag = f"{name}_pruned{round(ratio * 100):02d}"
        path = out / f"{tag}.onnx"
        say(f"pruned fp32 -> {path}")
        side = export_onnx(
            model,
            path,
            size,
            {**base, "pruned_ratio": ratio, "pruning": info},
            opset,
            parity_inputs=check_x,
        )
        rows.append(_variant_row(path, side, info["macs_after"]))
        if calib_x is not None:
            qpath = out / f"{tag}_int8.onnx"
            say(f"pruned int8 -> {qpath}")
            side = quantize_int8(path, qpath, calib_x, check_x, method=calib_method)
            rows.append(_variant_row(qpath, side, info["macs_after"]))
    calibration = None
    if data_dir is not None and temperature:
        calibration = calibrate_variants(
            [Path(r["file"]) for r in rows], data_dir, size, mean, std, seed, calib_split
        )
        for r in rows:
            r["calibration"] = calibration[r["file"]]
    summary = {
        "checkpoint": str(checkpoint),
        "arch": ck.arch,
        "input_size": list(size),
        "data": None if data_dir is None else str(data_dir),
        "check_images": int(check_x.shape[0]),
        "calibration_images": 0 if calib_x is None else int(calib_x.shape[0]),
        "variants": rows,
    }
    # Temporary name, then rename (vinenav.io.outputs); `vinenav export` claimed it.
    write_text(out / "export.json", json.dumps(summary, indent=2) + "\n", overwrite=True)
    return summary


def calibrate_variants(
    paths: Sequence[Path],
    data_dir: str | Path,
    size: tuple[int, int],
    mean: Sequence[float],
    std: Sequence[float],
    seed: int,
    split: str = "val",
    n: int = 1000,
) -> dict[str, dict[str, Any]]:
    """Fit each model's temperature on up to ``n`` images of ``split``, store it in its
    sidecar (the runtime divides the logits by it) and return the fit and the ECE before and
    after, per file."""
    from dataclasses import replace

    from vinenav.training.calibration import (
        expected_calibration_error,
        fit_temperature,
        softmax,
    )
    from vinenav.training.quantize import load_images

    x, y = load_images(data_dir, split, n, size, list(mean), list(std), seed)
    out: dict[str, dict[str, Any]] = {}
    for path in paths:
        logits = onnx_logits(path, x).astype(np.float64)
        t = fit_temperature(logits, y)
        side = read_sidecar(path)
        write_sidecar(path, replace(side, temperature=t))
        out[str(path)] = {
            "split": split,
            "n": int(y.size),
            "temperature": t,
            "before": expected_calibration_error(softmax(logits), y),
            "after": expected_calibration_error(softmax(logits, t), y),
        }
        log.info(
            "%s: temperature %.3f (ECE %.4f -> %.4f on %d %s images)",
            path.name,
            t,
            out[str(path)]["before"]["ece"],
            out[str(path)]["after"]["ece"],
            y.size,
            split,
        )
    return out


def format_summary(summary: Mapping[str, Any]) -> str:
    """The export summary as a fixed-width table (accuracy and latency once measured)."""
    head = (
        f"{'file':<32} {'prec':<5} {'pruned':>6} {'MB':>6} {'MMACs':>6} {'maxdiff':>9} "
        f"{'agree':>6} {'acc%':>6} {'ms':>6}"
    )
    lines = [head, "-" * len(head)]
    for r in summary["variants"]:
        macs = "" if r["macs"] is None else f"{r['macs'] / 1e6:.0f}"
        diff = "" if r["max_abs_diff"] is None else f"{r['max_abs_diff']:.2e}"
        agree = "" if r["class_agreement"] is None else f"{r['class_agreement']:.3f}"
        acc = f"{100 * r['accuracy']:.2f}" if "accuracy" in r else ""
        ms = f"{r['latency_ms']['median_ms']:.2f}" if "latency_ms" in r else ""
        lines.append(
            f"{Path(r['file']).name:<32} {r['precision']:<5} {r['pruned_ratio']:>6.2f} "
            f"{r['size_mb']:>6.2f} {macs:>6} {diff:>9} {agree:>6} {acc:>6} {ms:>6}"
        )
    return "\n".join(lines)
