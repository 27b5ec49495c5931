"""The ``vinenav bench`` section "cnn" (one thread throughout), and the accuracy/latency
trade-off of exported variants (``vinenav export --evaluate``).

cnn: per architecture, the latency of torch eager fp32 (what a user would otherwise
run), ONNX Runtime fp32 / fp16 / int8 and pruned + int8, plus preprocessing.
Untrained (randomly initialised) networks are used: speed does not depend on the weights.
"""

from __future__ import annotations

import functools
import json
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vinenav.bench.timing import time_ms
from vinenav.cnn.preprocess import IMAGENET_MEAN, IMAGENET_STD, preprocess
from vinenav.io.outputs import write_text

BENCH_ARCHS: tuple[str, ...] = ("mobilenetv1_100", "efficientnet_lite0")
VARIANTS: tuple[str, ...] = (
    "torch_eager_fp32",
    "onnx_fp32",
    "onnx_fp16",
    "onnx_int8",
    "onnx_pruned_int8",
)


def one_thread() -> None:
    """torch and OpenCV on the calling thread only."""
    import torch

    torch.set_num_threads(1)
    cv2.setNumThreads(1)


def build_variants(
    arch: str,
    out_dir: Path,
    input_size: tuple[int, int] = (224, 224),
    prune_ratio: float = 0.3,
    calib: int = 16,
    seed: int = 0,
) -> dict[str, Any]:
    """Untrained ``arch`` as torch module and the four ONNX files (random calibration)."""
    import copy

    import torch

    from vinenav.training.export import export_onnx, random_inputs
    from vinenav.training.models import build_model
    from vinenav.training.prune import count_macs_params, prune_channels
    from vinenav.training.quantize import convert_fp16, quantize_int8

    torch.manual_seed(seed)
    model = build_model(arch, pretrained=None, verbose=False).eval()
    side = {"arch": arch, "mean": list(IMAGENET_MEAN), "std": list(IMAGENET_STD)}
    x_cal = random_inputs(input_size, n=calib, seed=seed)
    x_chk = random_inputs(input_size, n=4, seed=seed + 1)
    fp32 = out_dir / f"{arch}.onnx"
    export_onnx(model, fp32, input_size, side, parity_inputs=x_chk)
    convert_fp16(fp32, out_dir / f"{arch}_fp16.onnx", x_chk)
    quantize_int8(fp32, out_dir / f"{arch}_int8.onnx", x_cal, x_chk)
    pruned = copy.deepcopy(model)
    info = prune_channels(pruned, prune_ratio, input_size)
    pfp32 = out_dir / f"{arch}_pruned.onnx"
    export_onnx(
        pruned, pfp32, input_size, {**side, "pruned_ratio": prune_ratio}, parity_inputs=x_chk
    )
    quantize_int8(pfp32, out_dir / f"{arch}_pruned_int8.onnx", x_cal, x_chk)
    macs, params = count_macs_params(model, input_size)
    return {
        "torch": model,
        "files": {
            "onnx_fp32": fp32,
            "onnx_fp16": out_dir / f"{arch}_fp16.onnx",
            "onnx_int8": out_dir / f"{arch}_int8.onnx",
            "onnx_pruned_int8": out_dir / f"{arch}_pruned_int8.onnx",
        },
        "macs": macs,
        "params": params,
        "pruning": info,
    }


def bench_cnn(
    repeats: int = 100,
    archs: Sequence[str] = BENCH_ARCHS,
    input_size: tuple[int, int] = (224, 224),
    prune_ratio: float = 0.3,
    progress: bool = True,
    quick: bool = False,
) -> dict[str, Any]:
    """The "cnn" section: per-frame latency of every variant, one thread, batch 1."""
    if quick:
        repeats = min(repeats, 10)
    import torch
    from tqdm import tqdm

    from vinenav.cnn.runtime import OnnxClassifier

    one_thread()
    h, w = input_size
    rng = np.random.default_rng(0)
    frame = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    x = preprocess(frame, input_size)
    result: dict[str, Any] = {
        "threads": 1,
        "input": f"{h}x{w}",
        "batch": 1,
        "weights": "untrained (random init): speed only",
        "preprocess_640x480": time_ms(lambda: preprocess(frame, input_size), repeats * 5),
        "archs": {},
    }
    with tempfile.TemporaryDirectory(prefix="vinenav-bench-") as tmp:
        # The runtime's own path (same function, one-pass normalisation) on a trivial graph.
        probe = build_variants_probe(Path(tmp), input_size)
        result["runtime_preprocess_640x480"] = time_ms(
            functools.partial(probe.preprocess, frame), repeats * 5
        )
    bar = tqdm(archs, desc="bench cnn", disable=not progress, leave=False)
    with tempfile.TemporaryDirectory(prefix="vinenav-bench-") as tmp:
        for arch in bar:
            v = build_variants(arch, Path(tmp), input_size, prune_ratio)
            model, xt = v["torch"], torch.from_numpy(x)
            with torch.inference_mode():
                eager = functools.partial(model, xt)
                row: dict[str, Any] = {"torch_eager_fp32": time_ms(eager, repeats)}
            for name, path in v["files"].items():
                clf = OnnxClassifier(path, threads=1)
                row[name] = time_ms(functools.partial(clf.logits_from_tensor, x), repeats)
                row[name]["size_mb"] = path.stat().st_size / 1e6
            base = row["torch_eager_fp32"]["median_ms"]
            row["speedup_vs_torch"] = {k: base / row[k]["median_ms"] for k in VARIANTS}
            row["macs"] = v["macs"]
            row["params"] = v["params"]
            row["pruned"] = {
                "ratio": prune_ratio,
                "macs": v["pruning"]["macs_after"],
                "macs_reduction": v["pruning"]["macs_reduction"],
                "params": v["pruning"]["params_after"],
            }
            result["archs"][arch] = row
    return result


def build_variants_probe(tmp: Path, input_size: tuple[int, int]) -> Any:
    """An OnnxClassifier over a one-node graph: lets the runtime's preprocessing be timed."""
    import onnx
    from onnx import TensorProto, helper

    from vinenav.cnn.runtime import OnnxClassifier
    from vinenav.cnn.sidecar import write_sidecar

    graph = helper.make_graph(
        [helper.make_node("ReduceMean", ["input"], ["logits"], axes=[2, 3], keepdims=0)],
        "probe",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, ["N", 3, *input_size])],
        [helper.make_tensor_value_info("logits", TensorProto.FLOAT, ["N", 3])],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    path = tmp / "probe.onnx"
    onnx.save(model, str(path))
    write_sidecar(
        path,
        {
            "labels": ["left", "center", "right"],
            "input_size": list(input_size),
            "mean": list(IMAGENET_MEAN),
            "std": list(IMAGENET_STD),
        },
    )
    return OnnxClassifier(path)


def measure_variants(
    summary: dict[str, Any],
    data: str | Path,
    split: str = "test",
    repeats: int = 50,
    out_dir: str | Path | None = None,
) -> dict[str, Any]:
    """Accuracy on ``split`` (``vinenav evaluate``'s code, through the runtime) and one-thread
    latency of every variant in an export summary; adds them to ``summary`` and writes the
    trade-off plot ``tradeoff.png`` next to ``export.json``."""
    from vinenav.cnn.runtime import OnnxClassifier
    from vinenav.training.evaluate import evaluate
    from vinenav.training.export import random_inputs

    rows = summary["variants"]
    for r in rows:
        result = evaluate(r["file"], data, split, threads=1)
        r["accuracy"] = float(result["report"]["accuracy"])
        r["eval_n"] = int(result["n"])
        clf = OnnxClassifier(r["file"], threads=1)
        h, w = clf.input_size
        x = random_inputs((h, w), n=1)
        r["latency_ms"] = time_ms(functools.partial(clf.logits_from_tensor, x), repeats)
    ref = next(r for r in rows if r["precision"] == "fp32" and r["pruned_ratio"] == 0.0)
    for r in rows:
        r["accuracy_drop_points"] = 100.0 * (ref["accuracy"] - r["accuracy"])
        r["macs_reduction"] = 1.0 - r["macs"] / ref["macs"]
    summary["evaluated_on"] = {"data": str(data), "split": split}
    out = Path(out_dir) if out_dir is not None else Path(ref["file"]).parent
    summary["tradeoff_png"] = str(plot_tradeoff(rows, out / "tradeoff.png"))
    write_text(out / "export.json", json.dumps(summary, indent=2) + "\n", overwrite=True)
    return summary


def plot_tradeoff(rows: Sequence[Mapping[str, Any]], path: Path) -> Path:
    """Accuracy against MACs and against latency, one marker per precision."""
    from vinenav.viz.figure import figure

    with figure(path, 1, 2, figsize=(10, 4), dpi=120) as (fig, axes):
        for prec, marker in (("fp32", "o"), ("fp16", "s"), ("int8", "^")):
            sel = sorted(
                (r for r in rows if r["precision"] == prec), key=lambda r: r["pruned_ratio"]
            )
            if not sel:
                continue
            acc = [100.0 * r["accuracy"] for r in sel]
            axes[0].plot([r["macs"] / 1e6 for r in sel], acc, marker=marker, label=prec)
            latency = [r["latency_ms"]["median_ms"] for r in sel]
            axes[1].plot(latency, acc, marker=marker, label=prec)
            for r, a in zip(sel, acc, strict=True):
                axes[0].annotate(f"{r['pruned_ratio']:.0%}", (r["macs"] / 1e6, a), fontsize=7)
        axes[0].set_xlabel("MMACs per frame")
        axes[1].set_xlabel("median latency, 1 thread [ms]")
        for ax in axes:
            ax.set_ylabel("test accuracy [%]")
            ax.grid(alpha=0.3)
            ax.legend()
        fig.suptitle("Pruning ratio / precision trade-off (labels: share of channels pruned)")
    return path
