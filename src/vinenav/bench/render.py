"""The ``render`` section of ``vinenav bench``: simulator frame rates on this machine.

Colour + depth at 640x480 with depth aligned to colour (one pass) and with separate
intrinsics (two passes), the CNN data set's colour-only 224x224 frames, and a full
environment step (render + sensor model), in the default vineyard on a path along the lane.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from vinenav.bench.timing import measure
from vinenav.sim import gl
from vinenav.sim.camera import CameraPose, RgbdCamera
from vinenav.sim.config import SimConfig
from vinenav.sim.vineyard import DEFAULT_PRESET, generate
from vinenav.sim.wrappers import make_env

import mujoco  # noqa: E402  isort: skip


def _poses(vy: Any, n: int) -> list[CameraPose]:
    xs = np.linspace(1.0, vy.length_m - 3.0, n)
    return [
        CameraPose(
            float(x),
            float(vy.centerline_y(x)) + 0.1 * math.sin(x),
            0.45,
            float(vy.centerline_heading(x)),
        )
        for x in xs
    ]


def _fps(cam: RgbdCamera, poses: list[CameraPose]) -> float:
    """Frames per second over the poses (throughput); the first, untimed frame uploads the
    textures."""
    pose = itertools.cycle(poses).__next__
    return round(measure(lambda: cam.render(pose()), len(poses), warmup=1).mean_fps, 2)


def bench_render(quick: bool = False) -> dict[str, Any]:
    n = 10 if quick else 40
    vy = generate(DEFAULT_PRESET, 0, length_m=20.0)
    model = mujoco.MjModel.from_xml_string(vy.xml)
    poses = _poses(vy, n)
    out: dict[str, Any] = {
        "backend": gl.BACKEND,
        "vineyard": DEFAULT_PRESET,
        "geoms": int(model.ngeom),
        "frames": n,
    }
    with RgbdCamera(model, aligned=True) as cam:
        out["aligned_640x480_fps"] = _fps(cam, poses)
    with RgbdCamera(model, aligned=False) as cam:
        out["separate_640x480_fps"] = _fps(cam, poses)
    with RgbdCamera(model, color_size=(224, 224), depth=False) as cam:
        out["color_224x224_fps"] = _fps(cam, poses)
    shadowed = generate(DEFAULT_PRESET, 0, length_m=20.0, shadows=True)
    with RgbdCamera(mujoco.MjModel.from_xml_string(shadowed.xml), aligned=True) as cam:
        out["aligned_shadows_640x480_fps"] = _fps(cam, poses[: max(4, n // 4)])
    # A whole environment step: physics, collision, render, depth noise, colour jitter.
    from vinenav.core.types import Command, Source

    with make_env(SimConfig(row_length_m=20.0)) as env:
        env.reset(seed=0, options={"pose": (1.0, 0.0, 0.0)})
        cmd = Command(0.5, 0.0, Source.DEPTH, "bench")
        out["env_step_fps"] = round(measure(lambda: env.step(cmd), n, warmup=1).mean_fps, 2)
    return out
