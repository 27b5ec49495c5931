"""The training script under torchrun with two CPU processes (gloo)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from vinenav.training.models import load_checkpoint

pytestmark = [pytest.mark.train, pytest.mark.slow]


def test_ddp_two_cpu_processes(tiny_dataset: Callable[..., Path], tmp_path: Path) -> None:
    data = tiny_dataset(per_class=6)
    out = tmp_path / "ddp"
    torchrun = Path(sys.executable).with_name("torchrun")
    cmd = [
        str(torchrun),
        "--standalone",
        "--nproc_per_node",
        "2",
        "-m",
        "vinenav",
        "-v",  # INFO: each rank's "wrote" line is logged
        "train",
        "--data",
        str(data),
        "--out",
        str(out),
        "--input-size",
        "48",
        "48",
        "--epochs",
        "2",
        "--batch-size",
        "8",
        "--freeze-blocks",
        "3",
        "--threads",
        "1",
        "--device",
        "cpu",
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["world_size"] == 2
    # Both ranks' shards are summed: 12 training samples (4 per class), 3 validation.
    assert metrics["train_samples"] == 12
    assert metrics["val_samples"] == 3
    assert proc.stderr.count("INFO vinenav.training.train: wrote ") == 1  # only rank 0 writes
    assert load_checkpoint(out).arch == "efficientnet_lite0"
