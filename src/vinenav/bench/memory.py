"""Resident memory of the torch-free robot runtime: planner + ONNX model in a fresh process.

:func:`runtime_memory` runs this module in a new interpreter (``python -m
vinenav.bench.memory MODEL FRAMES``, an internal entry point), which loads the planner and the
model, plans ``FRAMES`` frame pairs whose depth fails (so the CNN runs every time) and prints
one JSON line read from /proc/self/status. Only this module's own imports count: nothing
here may import torch.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


def probe(model: str | Path, frames: int) -> dict[str, Any]:
    """This process's VmRSS / VmHWM (MB) after loading ``model`` and planning ``frames``."""
    from vinenav.cnn.runtime import OnnxClassifier
    from vinenav.core.settings import VinenavConfig
    from vinenav.factory import create_planner

    clf = OnnxClassifier(model, threads=1)
    # One frame pair re-sent on purpose: without the frozen-camera stop (else a stop after 0.5 s).
    cfg = VinenavConfig()
    cfg = dataclasses.replace(cfg, planner=dataclasses.replace(cfg.planner, max_frozen_s=0.0))
    planner = create_planner(cfg, clf, on_missing_model="raise")
    rng = np.random.default_rng(0)
    depth = np.zeros((480, 640), np.uint16)
    rgb = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    cmd = None
    for _ in range(frames):
        cmd = planner.step(depth, rgb)
    status: dict[str, float] = {}
    with open("/proc/self/status", encoding="utf-8") as f:
        for line in f:
            key, _, value = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                status[key] = int(value.split()[0]) / 1024
    return {
        "vmrss_mb": status["VmRSS"],
        "peak_rss_mb": status["VmHWM"],
        "torch_imported": "torch" in sys.modules,
        "last_source": None if cmd is None else str(cmd.source),
    }


def runtime_memory(model: str | Path, frames: int = 200) -> dict[str, Any]:
    """Resident memory of a fresh process that loads planner + model and runs ``frames``.

    VmRSS (now) and VmHWM (peak) from /proc: ru_maxrss would also count the pages the
    child shared with this (torch-laden) parent between fork and exec.
    """
    done = subprocess.run(
        [sys.executable, "-m", "vinenav.bench.memory", str(model), str(frames)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    if done.returncode != 0:
        lines = done.stderr.strip().splitlines()  # the last line names the exception
        why = lines[-1] if lines else f"exit code {done.returncode}"
        raise RuntimeError(f"runtime memory probe failed: {why}")
    out: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    out["frames"] = frames
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 2:
        print("usage: python -m vinenav.bench.memory MODEL FRAMES", file=sys.stderr)
        return 2
    print(json.dumps(probe(args[0], int(args[1]))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
