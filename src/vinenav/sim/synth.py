"""Labelled RGB frames for the CNN backup, rendered in procedural vineyards.

Like the paper's videos: ``center`` frames look along the row (yaw ~ 0), ``left`` frames have
the camera turned ~45 deg towards the left side of the row (yaw > 0 in REP 103), ``right``
frames ~45 deg towards the right side (yaw < 0). Each vineyard model is built once and
rendered for many frames from random places in its lane, with random mount height, pitch,
roll, sun, exposure and white balance. Only colour is rendered, directly at the requested
size with the colour intrinsics scaled (the same as resizing a 640x480 frame).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from vinenav.core.camera import CameraConfig
from vinenav.core.types import LABELS
from vinenav.datasets.layout import MANIFEST, Sample, append_manifest, write_manifest
from vinenav.errors import ConfigError
from vinenav.sim.camera import CameraPose, RgbdCamera
from vinenav.sim.sensor import ColorJitter, SensorConfig, apply_rgb
from vinenav.sim.vineyard import PRESETS, Vineyard, generate

import mujoco  # noqa: E402  isort: skip  (vinenav.sim set MUJOCO_GL above)


@dataclass(frozen=True)
class YawRanges:
    """Camera yaw relative to the row (deg, REP 103) for each class: centre and half width."""

    center: tuple[float, float] = (0.0, 7.0)
    left: tuple[float, float] = (45.0, 10.0)
    right: tuple[float, float] = (-45.0, 10.0)

    def draw(self, label: str, rng: np.random.Generator) -> float:
        mid, half = getattr(self, label)
        return float(rng.uniform(mid - half, mid + half))


def _sample_pose(
    vy: Vineyard, rng: np.random.Generator, yaw_rel_deg: float
) -> tuple[CameraPose, dict[str, float]]:
    x = float(rng.uniform(0.5, vy.length_m - 3.0))
    margin = vy.spacing_m / 2 - 0.45
    offset = float(rng.uniform(-margin, margin))
    heading = float(vy.centerline_heading(x))
    y = float(vy.centerline_y(x)) + offset / math.cos(heading)
    height = float(rng.uniform(0.35, 0.7))
    pitch = math.radians(float(rng.uniform(-10.0, 5.0)))
    roll = math.radians(float(rng.normal(0.0, 2.0)))
    pose = CameraPose(
        x, y, vy.ground_z(x) + height, heading + math.radians(yaw_rel_deg), pitch, roll
    )
    return pose, {"x": x, "offset": offset}


def _random_sun(cam: RgbdCamera, rng: np.random.Generator) -> None:
    az = rng.uniform(0, 2 * math.pi)
    el = rng.uniform(math.radians(15), math.radians(80))
    direction = (-math.cos(el) * math.cos(az), -math.cos(el) * math.sin(az), -math.sin(el))
    cam.set_light(
        direction, diffuse=float(rng.uniform(0.45, 0.95)), ambient=float(rng.uniform(0.15, 0.4))
    )


def generate_dataset(
    out_dir: str | Path,
    n: int,
    presets: Sequence[str] | None = None,
    seed: int = 0,
    size: tuple[int, int] = (224, 224),
    *,
    frames_per_vineyard: int = 60,
    append: bool = False,
    camera: CameraConfig | None = None,
    sensor: SensorConfig | None = None,
    yaw: YawRanges | None = None,
    progress: bool = True,
) -> list[Sample]:
    """Render ``n`` labelled frames (balanced over classes and presets) into ``out_dir``.

    ``size`` is (height, width). Returns the new samples, also written to the manifest.
    """
    names = list(PRESETS) if presets is None else list(presets)
    unknown = [p for p in names if p not in PRESETS]
    if unknown:
        raise ConfigError(f"unknown vineyard preset {unknown[0]!r} (known: {', '.join(PRESETS)})")
    if not names:
        raise ConfigError("no vineyard presets given")
    if n < 1:
        raise ConfigError(f"n must be at least 1, got {n}")
    if frames_per_vineyard < 1:
        raise ConfigError(f"frames_per_vineyard must be at least 1, got {frames_per_vineyard}")
    h, w = int(size[0]), int(size[1])
    if h < 16 or w < 16 or h > 1080 or w > 1920:
        raise ConfigError(f"size must be (height, width) between 16 and 1920 pixels, got {size}")
    root = Path(out_dir)
    if (root / MANIFEST).exists() and not append:
        raise FileExistsError(
            f"{root / MANIFEST} already exists: choose an empty folder or pass append=True"
        )
    for label in LABELS:
        (root / label).mkdir(parents=True, exist_ok=True)
    sensor = sensor or SensorConfig()
    yaw = yaw or YawRanges()
    rng = np.random.default_rng(seed)
    # Balanced classes: a shuffled label sequence; vineyards cycle through the presets.
    labels = [LABELS[i % 3] for i in range(n)]
    rng.shuffle(labels)
    samples: list[Sample] = []
    n_vineyards = math.ceil(n / frames_per_vineyard)
    bar = tqdm(total=n, desc="sim frames", unit="frame", disable=not progress)
    try:
        for v in range(n_vineyards):
            preset = names[v % len(names)]
            vy_seed = int(rng.integers(0, 2**31 - 1))
            vy = generate(
                preset, vy_seed, length_m=float(rng.uniform(15.0, 40.0)), offscreen=(w, h)
            )
            model = mujoco.MjModel.from_xml_string(vy.xml)
            with RgbdCamera(model, camera, color_size=(w, h), depth=False) as cam:
                for i in range(v * frames_per_vineyard, min(n, (v + 1) * frames_per_vineyard)):
                    label = labels[i]
                    yaw_deg = round(yaw.draw(label, rng), 3)  # as the manifest stores it
                    pose, _ = _sample_pose(vy, rng, yaw_deg)
                    _random_sun(cam, rng)
                    rgb, _ = cam.render(pose)
                    rgb = apply_rgb(rgb, rng, sensor, ColorJitter.draw(rng, sensor))
                    rel = f"{label}/sim_{seed}_{i:06d}.png"
                    ok = cv2.imwrite(
                        str(root / rel),
                        cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                        [cv2.IMWRITE_PNG_COMPRESSION, 1],
                    )
                    if not ok:
                        raise OSError(f"{root / rel}: could not write the image")
                    samples.append(
                        Sample(path=rel, label=label, source="sim", domain=preset, yaw_deg=yaw_deg)
                    )
                    bar.update(1)
    finally:
        bar.close()
    if append:
        append_manifest(root, samples)
    else:
        write_manifest(root, samples)
    return samples
