"""The auto-labeller's rule, its filters and its data-set writer."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.config import ConfigError, from_mapping
from vinenav.core.types import Command, Source
from vinenav.datasets.autolabel import (
    BETWEEN,
    BLURRED,
    JITTER,
    LABELLED,
    NOT_DEPTH,
    RATE,
    UNSTABLE,
    AutoLabelConfig,
    AutoLabeler,
    label_from_d,
    truth_label,
)
from vinenav.datasets.layout import read_manifest
from vinenav.datasets.writer import AutoLabelWriter, split_for_finetuning, wrong_share

W = 320
MIRROR = {"left": "right", "right": "left", "center": "center", None: None}


def test_the_rule_from_d() -> None:
    # 320 px wide: centre below 0.06 * 320 = 19.2 px, sides from 0.2 * 320 = 64 px.
    assert label_from_d(70.0, W, 0.06, 0.2) == "left"  # row end right of centre: camera looks left
    assert label_from_d(-70.0, W, 0.06, 0.2) == "right"
    assert label_from_d(19.0, W, 0.06, 0.2) == "center"
    assert label_from_d(40.0, W, 0.06, 0.2) is None  # dead band
    assert label_from_d(40.0, W, 0.06) == "left"  # no dead band without side_fraction
    with pytest.raises(ValueError, match=r"frame width must be positive, got 0"):
        label_from_d(1.0, 0, 0.06)
    with pytest.raises(ValueError, match=r"d must be a finite number of pixels, got nan"):
        label_from_d(float("nan"), W, 0.06)


@settings(max_examples=50, deadline=None)
@given(st.floats(-160, 160, allow_nan=False))
def test_mirroring_d_mirrors_the_label(d: float) -> None:
    assert label_from_d(-d, W, 0.06, 0.2) == MIRROR[label_from_d(d, W, 0.06, 0.2)]


@settings(max_examples=50, deadline=None)
@given(st.floats(-60, 60, allow_nan=False))
def test_mirroring_the_yaw_mirrors_the_truth(yaw: float) -> None:
    assert truth_label(-yaw, 7.0) == MIRROR[truth_label(yaw, 7.0)]


def test_truth_from_the_yaw() -> None:
    # REP 103: yaw > 0 is turned left, towards the left side of the row.
    assert [truth_label(y, 7.0) for y in (12.0, -12.0, 6.9, 7.0)] == [
        "left",
        "right",
        "center",
        "left",
    ]


def depth_cmd(d: float) -> Command:
    return Command(0.5, 0.0, Source.DEPTH, "window found", d)


SHARP = np.random.default_rng(0).integers(0, 256, (240, W, 3)).astype(np.uint8)


def test_stable_rate_limited_labels() -> None:
    lab = AutoLabeler(AutoLabelConfig())
    steps = [(0.0, 80), (0.1, 82), (0.2, 84), (0.3, 84), (0.75, 84)]
    got = [lab.offer(SHARP, depth_cmd(d), t) for t, d in steps]
    assert [(g.label, g.reason) for g in got] == [
        (None, UNSTABLE),
        (None, UNSTABLE),
        ("left", LABELLED),
        (None, RATE),
        ("left", LABELLED),
    ]
    assert got[2].d_px == 84 and got[2].sharpness is not None and got[2].sharpness > 1000
    cnn = Command(0.3, -0.5, Source.CNN, "no far field; cnn left 0.9")
    assert lab.offer(SHARP, cnn, 0.8).reason == NOT_DEPTH
    assert lab.offer(SHARP, depth_cmd(84), 0.9).reason == UNSTABLE  # the streak starts again


def test_jitter_dead_band_and_blur_are_refused() -> None:
    lab = AutoLabeler(AutoLabelConfig())
    # Spread 40 px over three frames > 0.05 * 320 = 16 px.
    assert [
        lab.offer(SHARP, depth_cmd(d), 0.1 * i).reason for i, d in enumerate((80, 120, 84))
    ] == [
        UNSTABLE,
        UNSTABLE,
        JITTER,
    ]
    lab.reset()
    assert [lab.offer(SHARP, depth_cmd(40), 0.1 * i).reason for i in range(3)][-1] == BETWEEN
    lab.reset()
    flat = np.full((240, W, 3), 128, np.uint8)
    blurred = [lab.offer(flat, depth_cmd(0), 0.1 * i) for i in range(3)][-1]
    assert (blurred.reason, blurred.sharpness) == (BLURRED, 0.0)


def test_the_rate_limit_is_per_class() -> None:
    lab = AutoLabeler(AutoLabelConfig(stable_frames=1))
    assert lab.offer(SHARP, depth_cmd(80), 0.0).label == "left"
    assert lab.offer(SHARP, depth_cmd(0), 0.1).label == "center"
    assert lab.offer(SHARP, depth_cmd(-80), 0.2).label == "right"
    assert lab.offer(SHARP, depth_cmd(80), 0.3).reason == RATE


def test_configuration_is_validated_with_the_key() -> None:
    with pytest.raises(
        ConfigError, match=r"autolabel.side_fraction: 0.05 is below center_fraction \(0.06\)"
    ):
        from_mapping(AutoLabelConfig, {"side_fraction": 0.05}, prefix="autolabel")
    with pytest.raises(ConfigError, match=r"autolabel.center_fraction: 0.7 must be less than 0.5"):
        from_mapping(AutoLabelConfig, {"center_fraction": 0.7}, prefix="autolabel")


def test_writer_lays_out_the_data_set_and_appends(tmp_path: Path) -> None:
    w = AutoLabelWriter(tmp_path / "auto", domain="dormant")
    s = w.add(SHARP[:8, :8], "left", 1.5, 70.0, yaw_deg=12.0, correct=True)
    assert s.path == "left/auto_dormant_000000.png"
    assert np.array_equal(cv2.imread(str(tmp_path / "auto" / s.path))[:, :, ::-1], SHARP[:8, :8])
    w.add(SHARP[:8, :8], "center", 2.0, 3.0, yaw_deg=9.0, correct=False)
    again = AutoLabelWriter(tmp_path / "auto", domain="dormant")  # a second run adds to it
    again.add(SHARP[:8, :8], "right", 0.5, -70.0)
    rows = read_manifest(tmp_path / "auto")
    assert [(r.path, r.label, r.source, r.domain, r.d_px, r.time_s, r.correct) for r in rows] == [
        ("left/auto_dormant_000000.png", "left", "auto", "dormant", 70.0, 1.5, True),
        ("center/auto_dormant_000001.png", "center", "auto", "dormant", 3.0, 2.0, False),
        ("right/auto_dormant_000002.png", "right", "auto", "dormant", -70.0, 0.5, None),
    ]
    assert wrong_share(rows) == 0.5  # one wrong of the two with a truth
    assert wrong_share(rows[2:]) is None
    split = split_for_finetuning(tmp_path / "auto", seed=0)
    assert {r.split for r in split} <= {"train", "val"}
    assert [r.split for r in read_manifest(tmp_path / "auto")] == [r.split for r in split]
