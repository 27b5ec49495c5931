"""Episode metrics from a hand-written log: the JSON figures, worked out by hand."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from vinenav.sim.evaluate import EpisodeLog, episode_metrics, summarize
from vinenav.sim.report import write_report


def _log(index: int, lateral: list[float], sources: list[str], outcome: str) -> EpisodeLog:
    log = EpisodeLog(index, seed=10 + index, vineyard="full_canopy", length_m=10.0, obstacle="")
    # Columns: t, x, y, yaw, lateral, heading, linear, angular, elapsed, sunlight.
    for i, lat in enumerate(lateral):
        last = i == len(lateral) - 1
        log.rows.append(
            (
                0.1 * i,
                1.0 + 3.0 * i,
                lat,
                0.0,
                lat,
                math.radians(2.0),
                1,
                0,
                0 if last else 0.004,
                0,
            )
        )
    log.sources = sources
    log.reasons = ["window found"] * len(sources)
    log.outcome = outcome
    log.geometry = {
        "circles": np.array([[2.0, 1.2, 0.1], [4.0, -1.2, 0.05]]),
        "kinds": np.array([0, 1], dtype=np.int8),
        "centerline": np.array([[0.0, 0.0], [10.0, 0.0]]),
        "obstacles": [],
        "spacing_m": 2.4,
    }
    return log


def test_episode_metrics_by_hand() -> None:
    # Lateral 0.3, -0.4, 0.0 at x = 1, 4, 7: RMS sqrt(0.25 / 3), max 0.4; after 5 m only x = 7.
    m = episode_metrics(_log(0, [0.3, -0.4, 0.0], ["depth", "cnn"], "row_end"))
    assert m["row_completed"] is True and m["collisions"] == 0
    assert m["lateral_rms_m"] == pytest.approx(math.sqrt(0.25 / 3), abs=1e-4)
    assert m["lateral_max_m"] == pytest.approx(0.4)
    assert m["lateral_rms_settled_m"] == 0.0
    assert m["heading_rms_deg"] == pytest.approx(2.0)
    assert m["source_share"] == {"depth": 0.5, "cnn": 0.5, "obstacle": 0.0, "stop": 0.0}
    assert m["planner_rate_hz"] == pytest.approx(250.0)
    assert m["distance_m"] == pytest.approx(6.0)
    assert m["distance_to_row_end_m"] == pytest.approx(3.0)


def test_summary_pools_frames_of_all_episodes(tmp_path: Path) -> None:
    logs = [_log(0, [0.3, 0.3], ["depth"], "row_end"), _log(1, [0.1, 0.1], ["stop"], "collision")]
    s = summarize(logs)
    assert s["episodes"] == 2 and s["rows_completed"] == 1 and s["collisions"] == 1
    assert s["row_completed_share"] == 0.5
    assert s["outcomes"] == {"collision": 1, "row_end": 1}
    assert s["lateral_rms_m"] == pytest.approx(math.sqrt((0.09 * 2 + 0.01 * 2) / 4), abs=1e-4)
    assert s["source_share"]["depth"] == 0.5 and s["source_share"]["stop"] == 0.5
    assert s["obstacle_episodes"] == 0 and s["min_obstacle_distance_m"] is None
    out = write_report(logs, {"total": s}, tmp_path / "rep", fps=5.0)
    assert (out / "trajectories.png").stat().st_size > 10_000
    assert (out / "lateral.png").stat().st_size > 10_000
    assert not (out / "overlay.gif").exists()  # no frames were kept
