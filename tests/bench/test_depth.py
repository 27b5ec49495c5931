"""Benchmark helpers: the lane interval from geometry, accuracy counting, the paper baseline."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vinenav.bench.depth import accuracy, lane_interval, paper_detector, random_scene
from vinenav.core.camera import Intrinsics
from vinenav.core.detector import detect_window
from vinenav.core.settings import DetectorConfig
from vinenav.synthetic.scenes import RowScene, render

CAM = Intrinsics(width=200, height=100, fx=100.0, fy=100.0, cx=100.0, cy=50.0)


def test_lane_interval_spans_lane_centre_to_vanishing_point() -> None:
    # 0.4 m right of the centre line: the lane centre 4 m ahead is 100 * 0.4 / 4 = 10 px left of
    # the vanishing point (at cx + 0.5 for a straight camera).
    lo, hi = lane_interval(RowScene(lateral_offset_m=0.4), CAM, 4.0, 2.0)
    assert (lo, hi) == pytest.approx((100.5 - 10 - 2, 100.5 + 2))
    # Turned left by 5 deg: the vanishing point moves right by f tan(5 deg).
    lo, hi = lane_interval(RowScene(yaw_deg=5.0), CAM, 4.0, 0.0)
    assert hi == pytest.approx(100.5 + 100 * math.tan(math.radians(5)))


def test_the_paper_detector_lets_a_far_sky_into_the_window() -> None:
    # Sky beyond range reads as far field: the paper's plain Algorithm 1 joins it to the row
    # end, so the window reaches the top row; this detector's sky cut keeps it below.
    depth, _ = render(RowScene(sky="far"), Intrinsics(), 0)
    ours = detect_window(depth, DetectorConfig(), 8000).window
    plain = detect_window(depth, paper_detector(DetectorConfig()), 8000).window
    assert ours is not None and plain is not None
    assert plain.y == 0 and ours.y > 0
    assert plain.area > ours.area


def test_random_scenes_are_reproducible_and_overridable() -> None:
    # The accuracy figures are the same in every run (and in the section's own process)
    # because the scenes come from a seeded generator only.
    rng_a, rng_b = np.random.default_rng(7), np.random.default_rng(7)
    first = [random_scene(rng_a) for _ in range(3)]
    assert first == [random_scene(rng_b) for _ in range(3)]
    assert first[0] != first[1]
    drawn = [random_scene(np.random.default_rng(s)) for s in range(40)]
    assert {s.sky for s in drawn} == {"far", "invalid"}
    assert min(s.yaw_deg for s in drawn) < 0 < max(s.yaw_deg for s in drawn)
    assert random_scene(np.random.default_rng(0), holes=0, sky="far").holes == 0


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


def test_the_depth_path_timing_has_a_stage_breakdown_against_the_budgets() -> None:
    from vinenav.bench.depth import GLUE_STAGES, STAGE_BUDGETS_MS, TARGET_FPS, time_depth_path
    from vinenav.core.settings import VinenavConfig
    from vinenav.core.stages import STAGES

    cfg = VinenavConfig()
    frames = [
        render(random_scene(np.random.default_rng(s)), cfg.camera.color, s)[0] for s in (1, 2)
    ]
    out = time_depth_path(frames, cfg, repeats=6, stages=True)
    # The keys the docs tables read stay; the breakdown sits beside them.
    assert {"median_ms", "p99_ms", "fps", "cpu_median_ms"} <= set(out)
    st = out["stages"]
    assert st["frames"] == 6
    assert set(st["median_ms"]) == set(STAGES) | {"glue"}
    assert st["median_ms"]["backup"] == 0.0  # depth mode: no CNN fallback
    assert st["median_ms"]["detector"] > 0.0 and st["median_ms"]["obstacle"] > 0.0
    assert (
        st["glue_stages"]
        == list(GLUE_STAGES)
        == ["frames", "mount", "law_lane", "shaping_telemetry"]
    )
    assert st["budget_ms"] == STAGE_BUDGETS_MS
    # The budgets fit the target's 0.5 ms a frame.
    assert sum(STAGE_BUDGETS_MS.values()) < 1e3 / TARGET_FPS
    assert set(st["within_budget"]) == set(STAGE_BUDGETS_MS)
    for name, ok in st["within_budget"].items():
        assert ok == (st["median_ms"][name] <= STAGE_BUDGETS_MS[name])
    assert "stages" not in time_depth_path(frames, cfg, repeats=3)


def test_stage_times_refuse_an_empty_clock() -> None:
    from vinenav.bench.depth import stage_times
    from vinenav.core.stages import StageClock

    with pytest.raises(ValueError, match="^no frames timed$"):
        stage_times(StageClock())
