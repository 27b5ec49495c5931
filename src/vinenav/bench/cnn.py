"""The ``vinenav bench`` sections "cnn" and "pipeline" (one thread throughout).

cnn: per architecture, the latency of torch eager fp32 (what a user would otherwise
run), ONNX Runtime fp32 / fp16 / int8 and pruned + int8, plus preprocessing.
pipeline: the planner's worst case (a 640 x 480 frame pair whose depth fails, so the
INT8 CNN decides) and the resident memory of a fresh torch-free runtime process.
Untrained (randomly initialised) networks are used for the cnn section: speed does not
depend on the weights.
"""

from __future__ import annotations

import functools
import json
import os
import resource
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vinenav.cnn.preprocess import IMAGENET_MEAN, IMAGENET_STD, preprocess

BENCH_ARCHS: tuple[str, ...] = ("mobilenetv1_100", "efficientnet_lite0")
VARIANTS: tuple[str, ...] = (
    "torch_eager_fp32",
    "onnx_fp32",
    "onnx_fp16",
    "onnx_int8",
    "onnx_pruned_int8",
)


def time_ms(fn: Callable[[], object], repeats: int, warmup: int = 5) -> dict[str, float]:
    """Median, p99 and mean wall time of ``fn()`` in milliseconds, and median thread CPU time.

    With one thread everything runs on the calling thread, so its CPU time is the work
    itself, without the time other processes on a shared machine held the core.
    """
    for _ in range(warmup):
        fn()
    wall = np.empty(repeats)
    cpu = np.empty(repeats)
    for i in range(repeats):
        c0 = time.thread_time()
        t0 = time.perf_counter()
        fn()
        wall[i] = time.perf_counter() - t0
        cpu[i] = time.thread_time() - c0
    ms = wall * 1e3
    return {
        "median_ms": float(np.median(ms)),
        "p99_ms": float(np.percentile(ms, 99)),
        "mean_ms": float(ms.mean()),
        "cpu_median_ms": float(np.median(cpu) * 1e3),
        "repeats": repeats,
    }


def _one_thread() -> None:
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

    _one_thread()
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


def _int8_model(tmp: Path) -> Path:
    """The bundled model when it is INT8, else an untrained INT8 mobilenetv1_100."""
    from vinenav.cnn.runtime import DEFAULT_MODEL
    from vinenav.cnn.sidecar import ModelError, read_sidecar

    try:
        if read_sidecar(DEFAULT_MODEL)["precision"] == "int8" and DEFAULT_MODEL.is_file():
            return DEFAULT_MODEL
    except ModelError:
        pass
    return Path(build_variants("mobilenetv1_100", tmp)["files"]["onnx_int8"])


def worst_case_frames(planner: Any, seed: int = 0) -> tuple[np.ndarray, np.ndarray, str]:
    """A 640 x 480 (depth, rgb) pair whose depth layer fails late, so the CNN decides.

    Sunlight washes out part of the depth map (RowScene.washout); among a few such
    frames the one is taken whose rejection costs the detector the most work.
    """
    from vinenav.core.settings import VinenavConfig
    from vinenav.core.types import Source
    from vinenav.synthetic.scenes import RowScene, render

    intr = VinenavConfig().camera.depth
    best: tuple[float, np.ndarray, np.ndarray, str] | None = None
    for i, washout in enumerate((0.5, 0.7, 0.8, 0.9, 0.95, 1.0)):
        scene = RowScene(washout=washout, yaw_deg=8.0, noise_k=0.01, holes=4)
        depth, rgb = render(scene, intr, seed + i)
        cmd = planner.step(depth, rgb)
        if cmd.source is not Source.CNN and not (cmd.probabilities and cmd.is_stop):
            continue
        cost = time_ms(functools.partial(planner.step, depth, rgb), 20, warmup=2)["median_ms"]
        if best is None or cost > best[0]:
            best = (cost, depth, rgb, cmd.reason)
    if best is None:
        # Nothing valid at all: the detector's cheapest failure, still a CNN frame.
        depth = np.zeros((intr.height, intr.width), np.uint16)
        rgb = render(RowScene(), intr, seed)[1]
        return depth, rgb, planner.step(depth, rgb).reason
    return best[1], best[2], best[3]


MEMORY_SCRIPT = """
import json, resource, sys, time
import numpy as np
from vinenav.core.settings import VinenavConfig
from vinenav.cnn.runtime import OnnxClassifier
from vinenav.factory import create_planner
clf = OnnxClassifier(sys.argv[1], threads=1)
planner = create_planner(VinenavConfig(), clf, on_missing_model="raise")
rng = np.random.default_rng(0)
depth = np.zeros((480, 640), np.uint16)
rgb = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
for _ in range(int(sys.argv[2])):
    cmd = planner.step(depth, rgb)
status = {}
for line in open("/proc/self/status"):
    key, _, value = line.partition(":")
    if key in ("VmRSS", "VmHWM"):
        status[key] = int(value.split()[0]) / 1024
print(json.dumps({
    "vmrss_mb": status["VmRSS"],
    "peak_rss_mb": status["VmHWM"],
    "torch_imported": "torch" in sys.modules,
    "last_source": str(cmd.source),
}))
"""


def runtime_memory(model: str | Path, frames: int = 200) -> dict[str, Any]:
    """Resident memory of a fresh process that loads planner + model and runs ``frames``.

    VmRSS (now) and VmHWM (peak) from /proc: ru_maxrss would also count the pages the
    child shared with this (torch-laden) parent between fork and exec.
    """
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(MEMORY_SCRIPT), str(model), str(frames)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    if done.returncode != 0:
        raise RuntimeError(f"runtime memory probe failed: {done.stderr.strip()[-500:]}")
    out: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    out["frames"] = frames
    return out


def bench_pipeline(
    repeats: int = 500,
    memory_frames: int = 200,
    model: str | Path | None = None,
    quick: bool = False,
) -> dict[str, Any]:
    """The "pipeline" section: planner worst case with an INT8 model, and runtime memory."""
    if quick:
        repeats, memory_frames = min(repeats, 50), min(memory_frames, 20)
    from vinenav.cnn.runtime import OnnxClassifier
    from vinenav.core.settings import VinenavConfig
    from vinenav.factory import create_planner

    _one_thread()
    with tempfile.TemporaryDirectory(prefix="vinenav-bench-") as tmp:
        path = Path(model) if model is not None else _int8_model(Path(tmp))
        clf = OnnxClassifier(path, threads=1)
        planner = create_planner(VinenavConfig(), clf, on_missing_model="raise")
        depth, rgb, reason = worst_case_frames(planner)
        cnn_only = time_ms(lambda: clf.predict(rgb), repeats)
        timing = time_ms(lambda: planner.step(depth, rgb), repeats)
        memory = runtime_memory(path, memory_frames)
        bundled = path.name == "default.onnx"
    return {
        "threads": 1,
        "frame": "640x480 depth uint16 + rgb uint8, sunlight wash-out: depth layer fails",
        "fallback_reason": reason,
        "model": {
            "file": path.name if bundled else "untrained mobilenetv1_100 int8",
            "arch": clf.sidecar["arch"],
            "precision": clf.precision,
            "pruned_ratio": clf.sidecar["pruned_ratio"],
            "input": f"{clf.input_size[0]}x{clf.input_size[1]}",
        },
        "worst_case": {
            **timing,
            "fps": 1e3 / timing["median_ms"],
            "fps_cpu": 1e3 / timing["cpu_median_ms"],
        },
        "cnn_predict_640x480": cnn_only,
        "memory": memory,
        "bench_process_maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }
