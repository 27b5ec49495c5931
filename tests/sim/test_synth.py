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
    OOD_KINDS,
    Appearance,
    ContinuousYaw,
    Dresser,
    Randomization,
    YawRanges,
    camera_with_hfov,
    decorate_xml,
    degrade,
    generate_dataset,
)
from vinenav.sim.vineyard import generate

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


def test_randomized_frames_with_out_of_distribution_frames(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    samples = generate_dataset(
        out,
        10,
        presets=["full_canopy"],
        seed=2,
        size=(30, 40),
        frames_per_vineyard=5,
        style="randomized",
        ood_share=0.5,
        progress=False,
    )
    ood = [s for s in samples if s.source == "ood"]
    rows = [s for s in samples if s.source == "sim"]
    # round(0.5 x 10) = 5 OOD frames after the 10 row frames, one of each kind in turn.
    assert len(rows) == 10 and len(ood) == 5
    assert sorted(s.domain for s in ood) == sorted(f"ood-{k}" for k in OOD_KINDS)
    for s in ood:
        assert s.path.startswith("ood/") and s.yaw_deg is None and s.label == "center"
        assert cv2.imread(str(out / s.path)).shape == (30, 40, 3)
    assert [s.path for s in read_manifest(out)] == [s.path for s in samples]


def test_out_of_distribution_frames_are_refused_where_they_cannot_be_made(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="out-of-distribution frames need --style randomized"):
        generate_dataset(tmp_path / "a", 3, ood_share=0.1, progress=False)
    with pytest.raises(ConfigError, match=r"ood_share must be in \[0, 1\], got 1.5"):
        generate_dataset(tmp_path / "b", 3, style="randomized", ood_share=1.5, progress=False)


def _dressed(seed: int, look: Appearance) -> tuple[object, Dresser]:
    import mujoco

    vy = generate("full_canopy", 3, length_m=12.0, offscreen=(40, 30))
    rng = np.random.default_rng(seed)
    model = mujoco.MjModel.from_xml_string(decorate_xml(vy, rng, look))
    return model, Dresser(model, rng, look)


def test_decorated_vineyards_get_clutter_row_end_objects_and_props() -> None:
    look = Appearance(
        stones_per_m=(2.0, 2.0),
        lane_weeds_per_m=(1.0, 1.0),
        tracks_share=1.0,
        row_end_objects=(3, 3),
    )
    model, dresser = _dressed(0, look)
    # 12 m of row: 24 stones; the tracks every metre from 0.5 to 17.5 m, two of them.
    assert dresser.part["stone"].size == 24
    assert dresser.part["track"].size == 2 * 18
    assert dresser.part["prop"].size >= 3  # a tree or a vehicle has two parts
    assert dresser.part["leaf"].size > 100 and dresser.part["wood"].size > 5
    # Every textured part points at one of the procedural materials, whose texels vary.
    for name in ("leaf", "wood", "post", "stone"):
        assert (model.geom_matid[dresser.part[name]] >= 0).all()  # type: ignore[attr-defined]
    adr, w, h, _ = dresser._tex("rt_leaf")
    texels = model.tex_data[adr : adr + w * h * 3]  # type: ignore[attr-defined]
    assert texels.min() < texels.max()


def test_the_season_sinks_a_share_of_the_leaves_and_frames_jitter_colours() -> None:
    model, dresser = _dressed(1, Appearance(leaf_keep=(0.5, 0.5), frame_jitter=0.1))
    z = model.geom_pos[dresser.part["leaf"], 2]  # type: ignore[attr-defined]
    sunk = float(np.mean(z < -50.0))
    assert 0.4 < sunk < 0.6  # half of the clusters, drawn one by one
    base = dresser.base_rgba.copy()
    dresser.frame(np.random.default_rng(0))
    ratio = model.geom_rgba[:, :3] / np.maximum(base[:, :3], 1e-6)  # type: ignore[attr-defined]
    lit = base[:, :3] > 0.05
    assert np.all(ratio[lit] >= 0.9 - 1e-6) and np.all(ratio[lit] <= 1.1 + 1e-6)
    assert not np.allclose(model.geom_rgba, base)  # type: ignore[attr-defined]
