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


#: ``dataset synth --style``: classic (the paper's frames, the old data path, reproducible)
#: or randomized (continuous yaw and per-vineyard/per-image randomisation for the real world).
STYLES: tuple[str, ...] = ("classic", "randomized")


@dataclass(frozen=True)
class YawRanges:
    """Camera yaw relative to the row (deg, REP 103) for each class: centre and half width."""

    center: tuple[float, float] = (0.0, 7.0)
    left: tuple[float, float] = (45.0, 10.0)
    right: tuple[float, float] = (-45.0, 10.0)

    def draw(self, label: str, rng: np.random.Generator) -> float:
        mid, half = getattr(self, label)
        return float(rng.uniform(mid - half, mid + half))


@dataclass(frozen=True)
class ContinuousYaw:
    """Every yaw in [-max_deg, max_deg], the class from the boundary: |yaw| <= boundary_deg is
    centre, yaw > boundary_deg left (the camera turned towards the row's left side), below
    -boundary_deg right. Classes stay balanced: the yaw is uniform within the drawn class."""

    max_deg: float = 60.0
    boundary_deg: float = 10.0

    def __post_init__(self) -> None:
        if not 0.0 < self.boundary_deg < self.max_deg <= 90.0:
            raise ConfigError(
                f"need 0 < boundary_deg < max_deg <= 90, got {self.boundary_deg}, {self.max_deg}"
            )

    def draw(self, label: str, rng: np.random.Generator) -> float:
        b, m = self.boundary_deg, self.max_deg
        lo, hi = {"center": (-b, b), "left": (b, m), "right": (-m, -b)}[label]
        return float(rng.uniform(lo, hi))


@dataclass(frozen=True)
class Randomization:
    """What ``--style randomized`` varies that the network must learn to ignore: per vineyard
    the colour camera's horizontal field of view; per image the mount height, pitch and roll,
    the sun, exposure and white balance (SensorConfig), blur (defocus or motion), sensor noise
    and JPEG compression."""

    hfov_deg: tuple[float, float] = (40.0, 100.0)
    height_m: tuple[float, float] = (0.3, 1.5)
    pitch_deg: tuple[float, float] = (-15.0, 15.0)
    roll_deg: tuple[float, float] = (-5.0, 5.0)
    blur_share: float = 0.4
    jpeg_share: float = 0.5
    noise_sd: tuple[float, float] = (0.0, 8.0)


def camera_with_hfov(camera: CameraConfig | None, hfov_deg: float) -> CameraConfig:
    """``camera`` (default: the D435i) with its colour stream's focal length set for a
    horizontal field of view of ``hfov_deg`` (square pixels, principal point kept)."""
    from dataclasses import replace

    base = camera or CameraConfig()
    fx = base.color.width / 2.0 / math.tan(math.radians(hfov_deg) / 2.0)
    return replace(base, color=replace(base.color, fx=fx, fy=fx))


def degrade(rgb: np.ndarray, rng: np.random.Generator, cfg: Randomization) -> np.ndarray:
    """Blur (defocus or motion), sensor noise and JPEG, each drawn per image."""
    out: np.ndarray = rgb
    if rng.random() < cfg.blur_share:
        if rng.random() < 0.5:
            sigma = float(rng.uniform(0.5, 1.8))
            out = cv2.GaussianBlur(out, (0, 0), sigma)
        else:
            k = int(rng.integers(3, 8))
            kernel: np.ndarray = np.zeros((k, k), np.float32)
            kernel[k // 2, :] = 1.0 / k
            rot = cv2.getRotationMatrix2D((k / 2 - 0.5, k / 2 - 0.5), float(rng.uniform(0, 180)), 1)
            kernel = cv2.warpAffine(kernel, rot, (k, k))
            kernel = (kernel / max(float(kernel.sum()), 1e-6)).astype(np.float32)
            out = cv2.filter2D(out, -1, kernel)
    sd = float(rng.uniform(*cfg.noise_sd))
    if sd > 0:
        noisy = out.astype(np.float32) + rng.normal(0.0, sd, out.shape).astype(np.float32)
        out = np.clip(noisy, 0, 255).astype(np.uint8)
    if rng.random() < cfg.jpeg_share:
        quality = int(rng.integers(25, 95))
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, quality])
        decoded = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if ok else None
        if decoded is not None:
            out = decoded
    return np.ascontiguousarray(out)


def _sample_pose(
    vy: Vineyard,
    rng: np.random.Generator,
    yaw_rel_deg: float,
    rand: Randomization | None = None,
) -> tuple[CameraPose, dict[str, float]]:
    x = float(rng.uniform(0.5, vy.length_m - 3.0))
    margin = vy.spacing_m / 2 - 0.45
    offset = float(rng.uniform(-margin, margin))
    heading = float(vy.centerline_heading(x))
    y = float(vy.centerline_y(x)) + offset / math.cos(heading)
    if rand is None:  # the classic draw, kept as it was (the old data path reproduces)
        height = float(rng.uniform(0.35, 0.7))
        pitch = math.radians(float(rng.uniform(-10.0, 5.0)))
        roll = math.radians(float(rng.normal(0.0, 2.0)))
    else:
        height = float(rng.uniform(*rand.height_m))
        pitch = math.radians(float(rng.uniform(*rand.pitch_deg)))
        roll = math.radians(float(rng.uniform(*rand.roll_deg)))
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
    yaw: YawRanges | ContinuousYaw | None = None,
    style: str = "classic",
    progress: bool = True,
) -> list[Sample]:
    """Render ``n`` labelled frames (balanced over classes and presets) into ``out_dir``.

    ``size`` is (height, width). ``style`` classic renders the paper's frames (yaw ranges of
    :class:`YawRanges`); randomized renders continuous yaw (:class:`ContinuousYaw`, unless
    ``yaw`` is given) with :class:`Randomization`'s field of view, mount, blur, noise and JPEG,
    its domain named ``PRESET-rand``. The manifest's yaw_deg is the ground truth (REP 103: > 0
    the camera turned left). Returns the new samples, also written to the manifest.
    """
    if style not in STYLES:
        raise ConfigError(f"unknown style {style!r} (known: {', '.join(STYLES)})")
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
    rand = Randomization() if style == "randomized" else None
    yaw = yaw or (YawRanges() if rand is None else ContinuousYaw())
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
            cam_cfg = camera
            if rand is not None:
                cam_cfg = camera_with_hfov(camera, float(rng.uniform(*rand.hfov_deg)))
            domain = preset if rand is None else f"{preset}-rand"
            with RgbdCamera(model, cam_cfg, color_size=(w, h), depth=False) as cam:
                for i in range(v * frames_per_vineyard, min(n, (v + 1) * frames_per_vineyard)):
                    label = labels[i]
                    yaw_deg = round(yaw.draw(label, rng), 3)  # as the manifest stores it
                    pose, _ = _sample_pose(vy, rng, yaw_deg, rand)
                    _random_sun(cam, rng)
                    rgb, _ = cam.render(pose)
                    rgb = apply_rgb(rgb, rng, sensor, ColorJitter.draw(rng, sensor))
                    if rand is not None:
                        rgb = degrade(rgb, rng, rand)
                    rel = f"{label}/sim_{seed}_{i:06d}.png"
                    ok = cv2.imwrite(
                        str(root / rel),
                        cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                        [cv2.IMWRITE_PNG_COMPRESSION, 1],
                    )
                    if not ok:
                        raise OSError(f"{root / rel}: could not write the image")
                    samples.append(
                        Sample(path=rel, label=label, source="sim", domain=domain, yaw_deg=yaw_deg)
                    )
                    bar.update(1)
    finally:
        bar.close()
    if append:
        append_manifest(root, samples)
    else:
        write_manifest(root, samples)
    return samples
