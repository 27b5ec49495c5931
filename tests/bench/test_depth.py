"""Benchmark helpers: the lane interval from geometry, accuracy counting, the paper baseline."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vinenav.bench.depth import accuracy, lane_interval, paper_detector, random_scene
from vinenav.core.camera import Intrinsics
from vinenav.core.settings import DetectorConfig
from vinenav.synthetic.scenes import RowScene

CAM = Intrinsics(width=200, height=100, fx=100.0, fy=100.0, cx=100.0, cy=50.0)


def test_lane_interval_spans_lane_centre_to_vanishing_point() -> None:
    # 0.4 m right of the centre line: the lane centre 4 m ahead is 100 * 0.4 / 4 = 10 px left of
    # the vanishing point (at cx + 0.5 for a straight camera).
    lo, hi = lane_interval(RowScene(lateral_offset_m=0.4), CAM, 4.0, 2.0)
    assert (lo, hi) == pytest.approx((100.5 - 10 - 2, 100.5 + 2))
    # Turned left by 5 deg: the vanishing point moves right by f tan(5 deg).
    lo, hi = lane_interval(RowScene(yaw_deg=5.0), CAM, 4.0, 0.0)
    assert hi == pytest.approx(100.5 + 100 * math.tan(math.radians(5)))


def test_paper_detector_switches_the_additions_off() -> None:
    plain = paper_detector(DetectorConfig())
    assert (plain.downsample, plain.sky_cut, plain.min_border_ratio) == (1, False, 0.0)
    assert plain.far_ratio == DetectorConfig().far_ratio


def test_random_scenes_stay_in_the_issue_ranges() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        s = random_scene(rng)
        assert abs(s.lateral_offset_m) <= 0.35 and abs(s.yaw_deg) <= 20
        assert 10 <= s.row_end_m <= 60 and 0 <= s.invalid_fraction <= 0.05
    assert random_scene(rng, holes=0).holes == 0


def test_accuracy_counts_hits_and_no_windows() -> None:
    intr = Intrinsics()
    scenes = [RowScene(), RowScene(sky="far"), RowScene(washout=0.9)]
    out = accuracy(DetectorConfig(), intr, 8000, scenes)
    # The washed-out frame gives no window and counts as a miss of the overall share.
    assert (out["frames"], out["found"], out["in_lane"]) == (3, 2, 2)
    assert out["in_lane_fraction"] == pytest.approx(2 / 3)
    assert out["in_lane_fraction_sky_far"] == 1.0
    assert out["in_lane_fraction_sky_invalid"] == 0.5
    assert out["outside_max_px"] == 0.0
