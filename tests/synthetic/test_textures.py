"""Procedural textures: value noise, grey shading textures, ground, noise frames."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.errors import ConfigError
from vinenav.synthetic.textures import (
    ground_texture,
    hsv_colour,
    random_texture_image,
    shade_texture,
    value_noise,
)


@settings(max_examples=25, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.integers(1, 40),
    st.integers(1, 40),
    st.integers(1, 5),
    st.integers(1, 9),
)
def test_value_noise_spans_zero_to_one(seed: int, h: int, w: int, octaves: int, cells: int) -> None:
    n = value_noise(np.random.default_rng(seed), (h, w), octaves=octaves, base_cells=cells)
    assert n.shape == (h, w) and n.dtype == np.float32
    assert n.min() >= 0.0 and n.max() <= 1.0
    if h * w > 1 and n.max() > n.min():
        assert n.min() == 0.0 and n.max() == pytest.approx(1.0)


def test_value_noise_is_reproducible_and_errors_are_named() -> None:
    a = value_noise(np.random.default_rng(3), (16, 16))
    b = value_noise(np.random.default_rng(3), (16, 16))
    assert np.array_equal(a, b)
    with pytest.raises(ConfigError, match=r"noise shape must be positive, got \(0, 4\)"):
        value_noise(np.random.default_rng(0), (0, 4))
    with pytest.raises(ConfigError, match="need octaves >= 1 and base_cells >= 1, got 0, 4"):
        value_noise(np.random.default_rng(0), (4, 4), octaves=0)


def test_hsv_colours_by_hand() -> None:
    assert hsv_colour(0.0, 1.0, 1.0) == (1.0, 0.0, 0.0)
    assert hsv_colour(120.0, 1.0, 0.5) == (0.0, 0.5, 0.0)
    assert hsv_colour(480.0, 1.0, 0.5) == (0.0, 0.5, 0.0)  # hue wraps at 360
    assert hsv_colour(77.0, 0.0, 0.25) == (0.25, 0.25, 0.25)


def test_shade_texture_without_contrast_is_white_and_darkens_with_it() -> None:
    flat = shade_texture(np.random.default_rng(0), 8, 0.0)
    assert flat.shape == (8, 8, 3) and (flat == 255).all()
    dark = shade_texture(np.random.default_rng(0), 32, 0.6)
    # Luminance 1 - 0.6 x noise, noise spanning [0, 1]: the darkest green texel is 0.4 x 255.
    assert dark[..., 1].min() == pytest.approx(102, abs=1) and dark[..., 1].max() == 255
    with pytest.raises(ConfigError, match=r"contrast must be in \[0, 1\], got 1.5"):
        shade_texture(np.random.default_rng(0), 8, 1.5)


def test_ground_texture_grass_share() -> None:
    soil, dark, grass = (0.5, 0.3, 0.2), (0.3, 0.2, 0.1), (0.1, 0.6, 0.1)
    bare = ground_texture(np.random.default_rng(1), 64, soil, dark, grass, 0.0).astype(float)
    assert (bare[..., 0] > bare[..., 1]).all()  # soil is redder than green everywhere
    green = ground_texture(np.random.default_rng(1), 64, soil, dark, grass, 0.5).astype(float)
    share = float(np.mean(green[..., 1] > green[..., 0]))
    assert 0.35 < share < 0.6  # about half the ground is grass
    with pytest.raises(ConfigError, match=r"grass_share must be in \[0, 1\], got -0.1"):
        ground_texture(np.random.default_rng(1), 8, soil, dark, grass, -0.1)


def test_random_texture_image_shape() -> None:
    img = random_texture_image(np.random.default_rng(5), 20, 30)
    assert img.shape == (20, 30, 3) and img.dtype == np.uint8 and img.std() > 0
