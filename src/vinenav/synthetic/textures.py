"""Procedural textures and colours (numpy/OpenCV only) for the randomised data sets.

Multi-octave value noise: random grids of increasing resolution, each upsampled to the
texture size and summed with halving weights, so every texture has blotches at several
scales (what leaves, soil, bark and clouds look like from a metre away) instead of a flat
colour. Colours are drawn in HSV so that hue, saturation and brightness vary separately.
"""

from __future__ import annotations

import colorsys

import cv2
import numpy as np

from vinenav.errors import ConfigError

RGB = tuple[float, float, float]


def value_noise(
    rng: np.random.Generator,
    shape: tuple[int, int],
    *,
    octaves: int = 4,
    base_cells: int = 4,
    persistence: float = 0.5,
) -> np.ndarray:
    """H x W float32 noise in [0, 1]: ``octaves`` grids of base_cells * 2**k cells, bicubic
    upsampled and summed with weights persistence**k, then stretched to the full range."""
    h, w = int(shape[0]), int(shape[1])
    if h < 1 or w < 1:
        raise ConfigError(f"noise shape must be positive, got {shape}")
    if octaves < 1 or base_cells < 1:
        raise ConfigError(f"need octaves >= 1 and base_cells >= 1, got {octaves}, {base_cells}")
    out = np.zeros((h, w), np.float32)
    weight = 1.0
    for k in range(octaves):
        cells = base_cells * 2**k
        grid = rng.random((min(cells, h) + 1, min(cells, w) + 1)).astype(np.float32)
        out += weight * cv2.resize(grid, (w, h), interpolation=cv2.INTER_CUBIC)
        weight *= persistence
    lo, hi = float(out.min()), float(out.max())
    return (out - lo) / max(hi - lo, 1e-6)


def hsv_colour(hue_deg: float, saturation: float, value: float) -> RGB:
    """An RGB colour in [0, 1] from hue (deg), saturation and value in [0, 1]."""
    r, g, b = colorsys.hsv_to_rgb((hue_deg % 360.0) / 360.0, saturation, value)
    return (float(r), float(g), float(b))


def random_colour(
    rng: np.random.Generator,
    hue_deg: tuple[float, float],
    saturation: tuple[float, float],
    value: tuple[float, float],
) -> RGB:
    """A colour with hue, saturation and value drawn uniformly within the ranges."""
    return hsv_colour(
        float(rng.uniform(*hue_deg)), float(rng.uniform(*saturation)), float(rng.uniform(*value))
    )


def shade_texture(
    rng: np.random.Generator, size_px: int, contrast: float, base_cells: int = 4
) -> np.ndarray:
    """size x size x 3 uint8 grey texture around white: multiplied by a geom's colour in the
    renderer it gives that colour blotches of +-``contrast`` (and a slight tint per blotch)."""
    if not 0.0 <= contrast <= 1.0:
        raise ConfigError(f"contrast must be in [0, 1], got {contrast}")
    n = value_noise(rng, (size_px, size_px), base_cells=base_cells)
    tint = value_noise(rng, (size_px, size_px), octaves=2, base_cells=2)
    lum = 1.0 - contrast * n
    rgb = np.stack(
        [lum * (1.0 - 0.08 * contrast * tint), lum, lum * (1.0 - 0.08 * contrast * (1 - tint))], -1
    )
    return np.clip(rgb * 255.0, 0, 255).astype(np.uint8)


def ground_texture(
    rng: np.random.Generator,
    size_px: int,
    soil: RGB,
    soil_dark: RGB,
    grass: RGB,
    grass_share: float,
) -> np.ndarray:
    """size x size x 3 uint8 ground: noisy soil between two tones with grass patches where
    a coarse noise exceeds the quantile 1 - ``grass_share``, and a fine grain on top."""
    if not 0.0 <= grass_share <= 1.0:
        raise ConfigError(f"grass_share must be in [0, 1], got {grass_share}")
    tone = value_noise(rng, (size_px, size_px), octaves=5, base_cells=6)[..., None]
    rgb = (1.0 - tone) * np.asarray(soil, np.float32) + tone * np.asarray(soil_dark, np.float32)
    if grass_share > 0:
        patches = value_noise(rng, (size_px, size_px), octaves=3, base_cells=3)
        cut = float(np.quantile(patches, 1.0 - grass_share))
        mask = np.clip((patches - cut) * 12.0, 0.0, 1.0)[..., None]
        blades = 0.75 + 0.5 * value_noise(rng, (size_px, size_px), octaves=2, base_cells=48)
        rgb = (1.0 - mask) * rgb + mask * np.asarray(grass, np.float32) * blades[..., None]
    grain = 0.85 + 0.3 * rng.random((size_px, size_px, 1)).astype(np.float32)
    return np.clip(rgb * grain * 255.0, 0, 255).astype(np.uint8)


def random_texture_image(rng: np.random.Generator, height: int, width: int) -> np.ndarray:
    """H x W x 3 uint8: a colourful noise image (an out-of-distribution frame: no row)."""
    layers = []
    for _ in range(3):
        cells = int(rng.integers(2, 24))
        layers.append(value_noise(rng, (height, width), base_cells=cells))
    mix = np.stack(layers, -1)
    a = np.asarray(random_colour(rng, (0, 360), (0.1, 1.0), (0.1, 1.0)), np.float32)
    b = np.asarray(random_colour(rng, (0, 360), (0.1, 1.0), (0.1, 1.0)), np.float32)
    rgb = a * (1.0 - mix) + b * mix
    return np.clip(rgb * 255.0, 0, 255).astype(np.uint8)
