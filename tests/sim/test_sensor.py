"""The sensor model: noise growing with z^2 (2 % at 2 m), invalid pixels, sunlight, colour."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vinenav.sim.sensor import (
    ColorJitter,
    NoisePool,
    SensorConfig,
    SunlightBursts,
    apply_depth,
    apply_rgb,
    wash_out,
)

QUIET = SensorConfig(invalid_share=0.0, rgb_noise_sd=0.0)


@pytest.mark.parametrize(("z", "sigma_mm"), [(2.0, 40.0), (4.0, 160.0)])
def test_depth_noise_grows_with_distance_squared(z: float, sigma_mm: float) -> None:
    rng = np.random.default_rng(0)
    mm = apply_depth(np.full((200, 200), z, np.float32), rng, QUIET, 8000).astype(float)
    assert mm.mean() == pytest.approx(z * 1000, abs=3)
    assert mm.std() == pytest.approx(sigma_mm, rel=0.05)


def test_range_limits_and_invalid_pixels() -> None:
    rng = np.random.default_rng(1)
    cfg = SensorConfig(depth_noise_at_2m=0.0, invalid_share=0.1)
    d = np.full((100, 100), 3.0, np.float32)
    d[0, :] = 9.0  # beyond the 8 m limit
    d[1, :] = 0.2  # nearer than the D435i's minimum
    d[2, :] = np.inf  # sky
    mm = apply_depth(d, rng, cfg, 8000)
    assert np.all(mm[:3] == 0)
    rest = mm[3:]
    assert np.count_nonzero(rest == 0) / rest.size == pytest.approx(0.1, abs=0.02)
    assert set(np.unique(rest).tolist()) == {0, 3000}


def test_wash_out_whole_frame_and_region() -> None:
    rng = np.random.default_rng(2)
    mm = np.full((60, 80), 2000, np.uint16)
    wash_out(mm, rng, region=False)
    assert np.count_nonzero(mm) / mm.size < 0.05
    mm = np.full((60, 80), 2000, np.uint16)
    wash_out(mm, rng, region=True)
    assert mm[:36, 24:56].max() == 0  # the centre of the upper 60 % is always lost


def test_sunlight_long_run_share() -> None:
    rng = np.random.default_rng(3)
    sun = SunlightBursts(SensorConfig(sunlight_share=0.3, sunlight_burst_frames=8.0))
    washed = np.array([sun.step(rng) for _ in range(40000)])
    assert washed.mean() == pytest.approx(0.3, abs=0.02)
    starts = np.count_nonzero(washed[1:] & ~washed[:-1])
    assert washed.sum() / starts == pytest.approx(8.0, rel=0.1)  # mean burst length
    never = SunlightBursts(SensorConfig(sunlight_share=0.0))
    assert not any(never.step(rng) for _ in range(1000))


def _runs(washed: np.ndarray) -> list[int]:
    """Lengths of the runs of washed frames (one that the sequence's end cuts short left out)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], washed.astype(np.int8), [0]])))
    runs = (edges[1::2] - edges[::2]).tolist()
    return runs[:-1] if washed[-1] else runs


def test_fixed_bursts_come_in_runs_of_n_at_the_share() -> None:
    rng = np.random.default_rng(5)
    cfg = SensorConfig(sunlight_share=0.5, sunlight_burst_frames=100.0, sunlight_fixed_bursts=True)
    sun = SunlightBursts(cfg)
    washed = np.array([sun.step(rng) for _ in range(200000)])
    assert not washed[0]  # every sequence starts in shade
    runs = _runs(washed)
    assert len(runs) > 500 and set(runs) == {100}
    assert washed.mean() == pytest.approx(0.5, abs=0.03)


def test_fixed_bursts_round_the_length_and_keep_one_frame_of_shade() -> None:
    # Share 0.99 with bursts of 3 would need 0.03 frames of shade: one frame is the least,
    # so the pattern is exactly shade, 3 washed, shade, 3 washed ... (share 3/4).
    cfg = SensorConfig(sunlight_share=0.99, sunlight_burst_frames=2.6, sunlight_fixed_bursts=True)
    sun = SunlightBursts(cfg)
    rng = np.random.default_rng(6)
    assert [sun.step(rng) for _ in range(9)] == [False, True, True, True] * 2 + [False]
    none = SunlightBursts(replace(cfg, sunlight_share=0.0))
    assert not any(none.step(rng) for _ in range(1000))


def test_rgb_exposure_and_white_balance() -> None:
    rng = np.random.default_rng(4)
    rgb = np.full((4, 4, 3), 50, np.uint8)
    out = apply_rgb(rgb, rng, QUIET, ColorJitter(gain=2.0, wb=(1.0, 0.5, 1.2)))
    assert out[0, 0].tolist() == [100, 50, 120]
    bright = apply_rgb(
        np.full((2, 2, 3), 200, np.uint8), rng, QUIET, ColorJitter(2.0, (1.0, 1.0, 1.0))
    )
    assert bright.max() == 255  # saturates, never wraps


def test_noise_pool_is_seeded() -> None:
    a = NoisePool(np.random.default_rng(5), (10, 12, 3)).normals(np.random.default_rng(6))
    b = NoisePool(np.random.default_rng(5), (10, 12, 3)).normals(np.random.default_rng(6))
    assert a.shape == (10, 12, 3)
    np.testing.assert_array_equal(a, b)
