"""Labelled simulator frames for the CNN: layout, labels from the camera yaw, determinism."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import cv2
import numpy as np
import pytest

from vinenav.config import ConfigError
from vinenav.datasets.layout import read_manifest
from vinenav.sim.synth import (
    ContinuousYaw,
    Randomization,
    YawRanges,
    camera_with_hfov,
    degrade,
    generate_dataset,
)

pytestmark = pytest.mark.sim


def test_generates_the_dataset_layout(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    samples = generate_dataset(
        out,
        6,
        presets=["dormant", "young_leaves"],
        seed=3,
        size=(32, 48),
        frames_per_vineyard=3,
        progress=False,
    )
    assert read_manifest(out) == samples
    assert Counter(s.label for s in samples) == {"left": 2, "center": 2, "right": 2}
    assert Counter(s.domain for s in samples) == {"dormant": 3, "young_leaves": 3}
    assert {s.source for s in samples} == {"sim"}
    for s in samples:
        assert s.path.startswith(f"{s.label}/")
        img = cv2.imread(str(out / s.path))
        assert img.shape == (32, 48, 3)
        assert s.yaw_deg is not None
        # REP 103: left = camera turned left (yaw > 0) by 45 +- 10 deg.
        lo, hi = {"left": (35, 55), "center": (-7, 7), "right": (-55, -35)}[s.label]
        assert lo <= s.yaw_deg <= hi


def test_same_seed_same_images(tmp_path: Path) -> None:
    a = generate_dataset(tmp_path / "a", 3, ["full_canopy"], seed=5, size=(24, 24), progress=False)
    b = generate_dataset(tmp_path / "b", 3, ["full_canopy"], seed=5, size=(24, 24), progress=False)
    assert a == b
    for s in a:
        assert (tmp_path / "a" / s.path).read_bytes() == (tmp_path / "b" / s.path).read_bytes()


def test_refuses_to_overwrite_but_appends_when_asked(tmp_path: Path) -> None:
    generate_dataset(tmp_path, 1, ["dormant"], seed=1, size=(16, 16), progress=False)
    with pytest.raises(
        FileExistsError, match=r"manifest.csv already exists: choose an empty folder"
    ):
        generate_dataset(tmp_path, 1, ["dormant"], seed=2, size=(16, 16), progress=False)
    generate_dataset(tmp_path, 2, ["dormant"], seed=2, size=(16, 16), append=True, progress=False)
    assert len(read_manifest(tmp_path)) == 3


def test_bad_arguments_are_named(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"unknown vineyard preset 'moon'"):
        generate_dataset(tmp_path, 1, ["moon"])
    with pytest.raises(ValueError, match=r"n must be at least 1, got 0"):
        generate_dataset(tmp_path, 0)
    with pytest.raises(ValueError, match=r"size must be \(height, width\) between 16 and 1920"):
        generate_dataset(tmp_path, 1, size=(8, 8))


def test_yaw_ranges_draw_inside_their_class() -> None:
    import numpy as np

    rng = np.random.default_rng(0)
    ranges = YawRanges(left=(30.0, 1.0))
    assert all(29.0 <= ranges.draw("left", rng) <= 31.0 for _ in range(50))


def test_the_randomized_style_draws_continuous_yaw_and_names_its_domain(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    samples = generate_dataset(
        out,
        6,
        presets=["dormant"],
        seed=4,
        size=(32, 48),
        frames_per_vineyard=3,
        style="randomized",
        progress=False,
    )
    assert Counter(s.label for s in samples) == {"left": 2, "center": 2, "right": 2}
    assert {s.domain for s in samples} == {"dormant-rand"}
    for s in samples:
        assert s.yaw_deg is not None
        lo, hi = {"left": (10, 60), "center": (-10, 10), "right": (-60, -10)}[s.label]
        assert lo <= s.yaw_deg <= hi
        assert cv2.imread(str(out / s.path)).shape == (32, 48, 3)
    with pytest.raises(ConfigError, match=r"unknown style 'fancy' \(known: classic, randomized\)"):
        generate_dataset(tmp_path / "x", 3, style="fancy", progress=False)


def test_continuous_yaw_and_the_camera_field_of_view() -> None:
    rng = np.random.default_rng(0)
    yaw = ContinuousYaw(60.0, 10.0)
    draws = {c: [yaw.draw(c, rng) for _ in range(200)] for c in ("left", "center", "right")}
    assert min(draws["left"]) >= 10 and max(draws["left"]) <= 60
    assert min(draws["center"]) >= -10 and max(draws["center"]) <= 10
    assert min(draws["right"]) >= -60 and max(draws["right"]) <= -10
    with pytest.raises(ConfigError, match=r"need 0 < boundary_deg < max_deg <= 90"):
        ContinuousYaw(10.0, 20.0)
    # 90 deg across 640 px: fx = 320 / tan(45 deg) = 320.
    cam = camera_with_hfov(None, 90.0)
    assert cam.color.fx == pytest.approx(320.0) and cam.color.fy == pytest.approx(320.0)


def test_degrade_keeps_the_frame_shape_and_type() -> None:
    rng = np.random.default_rng(1)
    rgb = rng.integers(0, 256, (30, 40, 3), dtype=np.uint8)
    every = Randomization(blur_share=1.0, jpeg_share=1.0, noise_sd=(5.0, 5.0))
    out = degrade(rgb, rng, every)
    assert out.shape == rgb.shape and out.dtype == np.uint8
    assert not np.array_equal(out, rgb)
    none = Randomization(blur_share=0.0, jpeg_share=0.0, noise_sd=(0.0, 0.0))
    np.testing.assert_array_equal(degrade(rgb, rng, none), rgb)
