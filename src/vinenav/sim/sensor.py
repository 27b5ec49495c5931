"""The D435i's imperfections on top of ideal renders: depth noise, invalid pixels, sunlight
washout, and RGB exposure / white balance.

Depth noise of a stereo camera grows with the square of the distance: sigma(z) = k z^2 with
``k = noise_at_2m / 2`` so that sigma is ``noise_at_2m`` (2 %) of the distance at 2 m.
Sunlight washout comes in bursts whose long-run share of washed frames is ``sunlight_share``:
by default a two-state Markov chain (burst lengths geometric with mean
``sunlight_burst_frames``); with ``sunlight_fixed_bursts`` every burst lasts exactly
``sunlight_burst_frames`` frames and the shade between two bursts is geometric with the mean
that keeps the share (at least one frame, so bursts never merge). A washed frame loses its
depth entirely or in a large region.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from vinenav.config import spec
from vinenav.core.frames import depth_mm


@dataclass(frozen=True)
class SensorConfig:
    """How far the simulated camera is from perfect."""

    depth_noise_at_2m: float = spec(
        0.02, "depth noise sigma as a fraction of the distance at 2 m", ge=0.0
    )
    invalid_share: float = spec(0.01, "share of depth pixels randomly invalid (0)", ge=0.0, le=1.0)
    min_depth_m: float = spec(0.3, "nearer than this the D435i reads invalid", ge=0.0)
    sunlight_share: float = spec(
        0.0, "share of frames whose depth is washed out by sunlight", ge=0.0, lt=1.0
    )
    sunlight_burst_frames: float = spec(
        8.0,
        "length of a washout burst in frames: the mean, or exactly this (rounded) with "
        "sunlight_fixed_bursts",
        ge=1.0,
        le=100000.0,
    )
    sunlight_fixed_bursts: bool = spec(
        False,
        "every washout burst lasts exactly sunlight_burst_frames frames (false: geometric "
        "lengths with that mean)",
    )
    sunlight_region_share: float = spec(
        0.5, "share of washed frames that lose a region rather than the whole frame", ge=0.0, le=1.0
    )
    exposure_sd_stops: float = spec(
        0.35, "RGB exposure variation, standard deviation in stops", ge=0.0
    )
    white_balance_sd: float = spec(0.06, "per-channel white-balance gain variation (sd)", ge=0.0)
    rgb_noise_sd: float = spec(2.0, "RGB pixel noise in 8-bit levels (sd)", ge=0.0)


@dataclass(frozen=True)
class ColorJitter:
    """One exposure and white balance, as an RGB camera's auto settings would pick them."""

    gain: float
    wb: tuple[float, float, float]

    @staticmethod
    def draw(rng: np.random.Generator, cfg: SensorConfig) -> ColorJitter:
        gain = float(2.0 ** rng.normal(0.0, cfg.exposure_sd_stops))
        wb = rng.normal(1.0, cfg.white_balance_sd, 3).clip(0.7, 1.3)
        return ColorJitter(gain, (float(wb[0]), float(wb[1]), float(wb[2])))


class NoisePool:
    """Pre-drawn noise, cut at a random offset per frame: drawing 640x480x3 normals every
    frame would cost more than rendering it. Same generator, same frames."""

    PAD = 61

    def __init__(self, rng: np.random.Generator, shape: tuple[int, ...]) -> None:
        h, w = shape[:2]
        self.shape = shape
        self.normal = rng.standard_normal(
            (h + self.PAD, w + self.PAD, *shape[2:]), dtype=np.float32
        )
        self.uniform = rng.random((h + self.PAD, w + self.PAD), dtype=np.float32)

    def _cut(self, pool: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        dy, dx = (int(v) for v in rng.integers(0, self.PAD + 1, 2))
        return pool[dy : dy + self.shape[0], dx : dx + self.shape[1]]

    def normals(self, rng: np.random.Generator) -> np.ndarray:
        return self._cut(self.normal, rng)

    def uniforms(self, rng: np.random.Generator) -> np.ndarray:
        return self._cut(self.uniform, rng)


def apply_rgb(
    rgb: np.ndarray,
    rng: np.random.Generator,
    cfg: SensorConfig,
    jitter: ColorJitter,
    pool: NoisePool | None = None,
) -> np.ndarray:
    """Exposure, white balance and pixel noise on an RGB uint8 frame."""
    gains = np.asarray(jitter.wb, dtype=np.float32) * np.float32(jitter.gain)
    out = cv2.transform(rgb, np.diag(gains).astype(np.float32))  # saturating per-channel gain
    if cfg.rgb_noise_sd > 0:
        noise = (
            pool.normals(rng)
            if pool is not None
            else rng.standard_normal(rgb.shape, dtype=np.float32)
        )
        out = cv2.scaleAdd(noise, float(cfg.rgb_noise_sd), out.astype(np.float32))
        out = np.clip(out, 0, 255).astype(np.uint8)
    return out


def glare(rgb: np.ndarray, rng: np.random.Generator, strength: float = 0.6) -> np.ndarray:
    """Sun glare: a bright blob in the upper part of the frame (RGB stays usable)."""
    h, w = rgb.shape[:2]
    cy, cx = rng.uniform(0.0, 0.45) * h, rng.uniform(0.1, 0.9) * w
    r = rng.uniform(0.25, 0.5) * max(h, w)
    yy, xx = np.ogrid[:h, :w]
    blob = np.exp(-((yy - cy) ** 2 + (xx - cx) ** 2) / (2 * r * r)).astype(np.float32)
    out = rgb.astype(np.float32) + (255.0 * strength) * blob[..., None]
    return np.clip(out, 0, 255).astype(np.uint8)


class SunlightBursts:
    """Bursts of washed-out frames at a long-run share of ``cfg.sunlight_share``; every
    sequence starts in shade."""

    def __init__(self, cfg: SensorConfig) -> None:
        self.cfg = cfg
        self.active = False
        share = cfg.sunlight_share
        self._p_leave = 1.0 / cfg.sunlight_burst_frames
        # Stationary share of the chain: p_enter / (p_enter + p_leave) = share.
        self._p_enter = share * self._p_leave / (1.0 - share) if share > 0 else 0.0
        self.fixed = cfg.sunlight_fixed_bursts
        self.length = max(1, round(cfg.sunlight_burst_frames))
        # Fixed bursts: mean shade N (1 - s) / s between bursts keeps the share s = N / (N + g)
        # (geometric, at least one frame: where that mean is under 1 the share tops out at
        # N / (N + 1)).
        gap = self.length * (1.0 - share) / share if share > 0 else math.inf
        self._p_gap_end = min(1.0, 1.0 / gap)
        self._burst_left = 0
        self._shade_left: int | None = None

    def step(self, rng: np.random.Generator) -> bool:
        if not self.fixed:
            u = rng.random()
            self.active = (u >= self._p_leave) if self.active else (u < self._p_enter)
            return self.active
        if self._p_gap_end == 0.0:
            self.active = False
            return False
        if self._shade_left is None:
            self._shade_left = self._gap(rng)
        if self._burst_left == 0 and self._shade_left == 0:
            self._burst_left = self.length
        if self._burst_left > 0:
            self._burst_left -= 1
            if self._burst_left == 0:
                self._shade_left = self._gap(rng)
            self.active = True
        else:
            self._shade_left -= 1
            self.active = False
        return self.active

    def _gap(self, rng: np.random.Generator) -> int:
        return int(rng.geometric(self._p_gap_end))


def apply_depth(
    depth_m: np.ndarray,
    rng: np.random.Generator,
    cfg: SensorConfig,
    max_depth_mm: int,
    washed: bool = False,
    pool: NoisePool | None = None,
) -> np.ndarray:
    """Ideal depth (m, inf = nothing) to a noisy uint16 mm frame with invalid pixels."""
    z = depth_m.astype(np.float32)
    if cfg.depth_noise_at_2m > 0:
        k = np.float32(cfg.depth_noise_at_2m / 2.0)
        noise = (
            pool.normals(rng)
            if pool is not None
            else rng.standard_normal(z.shape, dtype=np.float32)
        )
        with np.errstate(invalid="ignore"):  # inf stays inf: nothing was hit
            z = z + k * z * z * noise
    mm = depth_mm(z, max_depth_mm)  # the planner's policy: beyond range, inf (sky) -> 0
    mm[mm < int(cfg.min_depth_m * 1000)] = 0  # the D435i's minimum range
    if cfg.invalid_share > 0:
        u = pool.uniforms(rng) if pool is not None else rng.random(mm.shape, dtype=np.float32)
        mm[u < cfg.invalid_share] = 0
    if washed:
        wash_out(mm, rng, region=bool(rng.random() < cfg.sunlight_region_share))
    return mm


def wash_out(mm: np.ndarray, rng: np.random.Generator, region: bool) -> None:
    """Sunlight blinds the IR stereo pair: all depth lost, or a large region over the centre."""
    h, w = mm.shape
    if not region:
        keep = rng.random(mm.shape, dtype=np.float32) < 0.03
        mm[~keep] = 0
        return
    x0 = int(rng.uniform(0.0, 0.3) * w)
    x1 = int(rng.uniform(0.7, 1.0) * w)
    y1 = int(rng.uniform(0.6, 1.0) * h)
    mm[:y1, x0:x1] = 0
