"""The ``vinenav bench`` section "pipeline": the planner's worst case on one thread.

A 640 x 480 frame pair whose depth layer fails (sunlight wash-out), so the INT8 CNN decides,
timed through :meth:`Planner.step`, with the geometric cue fused (the default ``cnn.cue``)
and without it; the CNN alone, the cue alone and the planner's stages on that frame
(:func:`worst_case_stages`); and the resident memory of a fresh torch-free runtime process
(:mod:`vinenav.bench.memory`).
"""

from __future__ import annotations

import dataclasses
import functools
import resource
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.bench.cnn import build_variants, one_thread
from vinenav.bench.memory import runtime_memory
from vinenav.bench.timing import measure, time_ms
from vinenav.core.planner import Planner
from vinenav.core.settings import VinenavConfig
from vinenav.core.stages import StageClock
from vinenav.core.types import Source
from vinenav.core.vanishing import estimate
from vinenav.factory import create_planner
from vinenav.synthetic.scenes import RowScene, render


def _int8_model(tmp: Path) -> Path:
    """The bundled model when it is INT8, else an untrained INT8 mobilenetv1_100."""
    from vinenav.cnn.runtime import DEFAULT_MODEL
    from vinenav.cnn.sidecar import ModelError, read_sidecar

    try:
        if read_sidecar(DEFAULT_MODEL).precision == "int8" and DEFAULT_MODEL.is_file():
            return DEFAULT_MODEL
    except ModelError:
        pass
    return Path(build_variants("mobilenetv1_100", tmp)["files"]["onnx_int8"])


def resending(cfg: VinenavConfig) -> VinenavConfig:
    """``cfg`` without the frozen-camera stop: a benchmark re-sends one frame pair on purpose
    (with it, the planner would time its frozen-camera stop after 0.5 s)."""
    return dataclasses.replace(cfg, planner=dataclasses.replace(cfg.planner, max_frozen_s=0.0))


def worst_case_frames(planner: Planner, seed: int = 0) -> tuple[np.ndarray, np.ndarray, str]:
    """A 640 x 480 (depth, rgb) pair whose depth layer fails late, so the CNN decides.

    Sunlight washes out part of the depth map (RowScene.washout); among a few such
    frames the one is taken whose rejection costs the detector the most work.
    """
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


#: The worst case's target (issue 11): frames/s on one core.
TARGET_FPS = 200.0


def worst_case_stages(
    planner: Planner, depth: np.ndarray, rgb: np.ndarray, repeats: int
) -> dict[str, float]:
    """Median ms per stage of :meth:`Planner.step` on the pair (:mod:`vinenav.core.stages`;
    ``backup`` is the CNN with its preprocessing and the cue), from a pass of its own."""
    planner.stage_clock = StageClock()
    try:
        for _ in range(repeats):
            planner.step(depth, rgb)
        return planner.stage_clock.median_ms()
    finally:
        planner.stage_clock = None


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

    one_thread()
    with tempfile.TemporaryDirectory(prefix="vinenav-bench-") as tmp:
        path = Path(model) if model is not None else _int8_model(Path(tmp))
        clf = OnnxClassifier(path, threads=1)
        planner = create_planner(resending(VinenavConfig()), clf, on_missing_model="raise")
        depth, rgb, reason = worst_case_frames(planner)
        cnn_only = time_ms(lambda: clf.predict(rgb), repeats)
        timing = measure(lambda: planner.step(depth, rgb), repeats)
        # The same frames with the geometric cue off: what the cue (cnn.cue) costs.
        base = resending(VinenavConfig())
        off_cfg = dataclasses.replace(base, cnn=dataclasses.replace(base.cnn, cue="off"))
        planner_off = create_planner(off_cfg, clf, on_missing_model="raise")
        timing_off = measure(lambda: planner_off.step(depth, rgb), repeats)
        stages = worst_case_stages(planner, depth, rgb, repeats)
        intr = planner.intrinsics_for(None)
        cue_only = time_ms(lambda: estimate(rgb, intr.fx, intr.cx, intr.cy), repeats)
        memory = runtime_memory(path, memory_frames)
        bundled = path.name == "default.onnx"
    return {
        "threads": 1,
        "frame": "640x480 depth uint16 + rgb uint8, sunlight wash-out: depth layer fails",
        "fallback_reason": reason,
        "model": {
            "file": path.name if bundled else "untrained mobilenetv1_100 int8",
            "arch": clf.sidecar.arch,
            "precision": clf.precision,
            "pruned_ratio": clf.sidecar.pruned_ratio,
            "input": f"{clf.input_size[0]}x{clf.input_size[1]}",
        },
        "worst_case": {
            **timing.as_dict(),
            "fps": timing.fps,
            "fps_cpu": 1e3 / timing.cpu_median_ms,
        },
        "cue": VinenavConfig().cnn.cue,
        "target_fps": TARGET_FPS,
        "meets_target": timing.fps >= TARGET_FPS,
        "stages_median_ms": stages,
        "cue_640x480": cue_only,
        "worst_case_cue_off": {
            **timing_off.as_dict(),
            "fps": timing_off.fps,
            "fps_cpu": 1e3 / timing_off.cpu_median_ms,
        },
        "cnn_predict_640x480": cnn_only,
        "memory": memory,
        "bench_process_maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }
