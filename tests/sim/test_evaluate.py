"""Episode metrics from a hand-written log: the JSON figures, worked out by hand."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from vinenav.sim.evaluate import (
    EpisodeLog,
    episode_metrics,
    format_summary,
    row_end_line,
    summarize,
)
from vinenav.sim.report import write_report


def _log(
    index: int,
    lateral: list[float],
    sources: list[str],
    outcome: str,
    vineyard: str = "full_canopy",
    x: list[float] | None = None,
    row_end: list[tuple[float, int]] | None = None,
) -> EpisodeLog:
    log = EpisodeLog(index, seed=10 + index, vineyard=vineyard, length_m=10.0, obstacle="")
    # Columns: t, x, y, yaw, lateral, heading, linear, angular, elapsed, sunlight,
    # row_end_m, row_end_event.
    for i, lat in enumerate(lateral):
        last = i == len(lateral) - 1
        est, event = (math.nan, 0) if row_end is None or last else row_end[i]
        log.rows.append(
            (
                0.1 * i,
                1.0 + 3.0 * i if x is None else x[i],
                lat,
                0.0,
                lat,
                math.radians(2.0),
                1,
                0,
                0 if last else 0.004,
                0,
                est,
                event,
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
    assert m["lateral_max_settled_m"] == 0.0
    assert m["lateral_max_cnn_m"] == pytest.approx(0.4)  # the second frame, planned by the CNN
    only_depth = episode_metrics(_log(0, [0.3, -0.4, 0.0], ["depth", "depth"], "row_end"))
    assert only_depth["lateral_max_cnn_m"] is None
    assert m["heading_rms_deg"] == pytest.approx(2.0)
    assert m["source_share"] == {
        "depth": 0.5,
        "cnn": 0.5,
        "obstacle": 0.0,
        "stop": 0.0,
        "odometry": 0.0,  # the block follower's headland manoeuvre
    }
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
    assert (out / "row_end.png").stat().st_size > 10_000  # no estimates: the axes and the line
    assert not (out / "overlay.gif").exists()  # no frames were kept


# A row 10 m long driven from x = 1 to 7: the canopy end 9, 6, 5, 4, 3.5 m ahead on the
# planned frames (the closing pose at 7 m is planned from by no one). The planner saw an
# end 2 m ahead while it was 9 m away (a false estimate), nothing at 6 m, then 5.2, 4.1
# and 3.7 m, declaring the row end on the last.
ROW_END_X = [1.0, 4.0, 5.0, 6.0, 6.5, 7.0]
ROW_END = [(2.0, 0), (math.nan, 0), (5.2, 0), (4.1, 0), (3.7, 1)]


def test_row_end_figures_by_hand() -> None:
    log = _log(0, [0.0] * 6, ["depth"] * 5, "row_end", x=ROW_END_X, row_end=ROW_END)
    m = episode_metrics(log)["row_end"]
    assert m == {
        "closest_m": 3.5,  # within row_end.trigger_m (4 m): one event is due
        "reached": True,
        "events": 1,
        "event_truth_m": 3.5,
        "event_estimate_m": 3.7,
        "event_error_m": 0.2,
        # Within the 7 m range: errors +0.2, +0.1, +0.2 -> RMS sqrt(0.09 / 3), median 0.2.
        "frames_with_estimate": 3,
        "frame_error_rms_m": pytest.approx(math.sqrt(0.03), abs=1e-4),
        "frame_error_median_m": pytest.approx(0.2),
        "false_frames": 1,
    }


def test_row_end_summary_per_preset() -> None:
    # Episode 1 (dormant) never declared the row end; episode 2 (dormant) twice, the first
    # time 4 m before it with a +0.1 m error; episode 3 never came near it (x 1 to 3: the
    # end 9 to 7 m ahead), and declared nothing either.
    twice = [*ROW_END[:3], (4.1, 1), (3.7, 1)]
    logs = [
        _log(0, [0.0] * 6, ["depth"] * 5, "row_end", x=ROW_END_X, row_end=ROW_END),
        _log(1, [0.0] * 6, ["depth"] * 5, "row_end", "dormant", ROW_END_X),
        _log(2, [0.0] * 6, ["depth"] * 5, "timeout", "dormant", ROW_END_X, twice),
        _log(3, [0.0] * 3, ["stop"] * 2, "stalled", "dormant", [1.0, 2.0, 3.0]),
    ]
    s = summarize(logs)
    r = s["row_end"]
    assert (r["episodes"], r["reached"], r["one_event"]) == (4, 3, 1)
    assert (r["missed"], r["several_events"], r["not_reached"]) == (1, 1, 1)
    # Event errors: +0.2 (episode 0) and 4.1 - 4.0 = +0.1 (episode 2's first event).
    assert r["event_error_m"] == {
        "median": 0.15,
        "mean": 0.15,
        "min": 0.1,
        "max": 0.2,
        "p90_abs": 0.19,
    }
    assert r["event_truth_m"]["min"] == 3.5 and r["event_truth_m"]["max"] == 4.0
    assert r["false_frames"] == 2
    assert r["frame_error_rms_m"] == pytest.approx(math.sqrt(0.03), abs=1e-4)
    by = s["by_vineyard"]
    assert sorted(by) == ["dormant", "full_canopy"]
    assert by["dormant"]["episodes"] == 3 and by["dormant"]["rows_completed"] == 1
    assert by["dormant"]["row_end"]["missed"] == 1
    assert by["dormant"]["lateral_max_settled_m"] == 0.0
    assert by["dormant"]["lateral_max_cnn_m"] is None and by["dormant"]["cnn_share"] == 0.0
    assert summarize(logs[:1])["by_vineyard"] is None  # one preset: nothing to break down
    assert row_end_line(r) == (
        "row end: one event in 1/4 episodes (missed 1, several 1, end not reached 1); "
        "estimate at the event "
        "+0.15 m off (median, |error| p90 0.19 m), fired 3.75 m before the end (3.50-4.00 m)"
    )
    figures = {
        "total": s,
        "mode": "dual",
        "mode_effective": "dual",
        "vineyard": ["full_canopy", "dormant"],
        "sunlight_share": 0.0,
        "wall_s": 1.0,
    }
    assert row_end_line(r) in format_summary(figures).splitlines()
    assert "washed out" not in format_summary(figures)  # no sunlight asked: nothing to say


def test_the_summary_says_how_much_was_washed_out() -> None:
    from vinenav.sim.evaluate import _washed_text

    # 100 frames at 0.5 and 300 at 0.1: (50 + 30) / 400 = 20 %.
    per = [
        {"frames": 100, "sunlight_frame_share": 0.5},
        {"frames": 300, "sunlight_frame_share": 0.1},
    ]
    assert _washed_text(per, 0.5) == " (washed out: 20% of frames)"
    assert _washed_text(per, 0.0) == ""
    assert _washed_text([], 0.5) == ""


def test_a_stop_for_the_row_end_at_the_row_end_reaches_it() -> None:
    # The row is 10 m long; the stall limit ended each episode with the robot stopped.
    def stalled(x_end: float, reason: str) -> EpisodeLog:
        log = _log(0, [0.0, 0.0, 0.0], ["depth", "stop"], "stalled", x=[1.0, 5.0, x_end])
        log.reasons = ["window found", reason]
        return log

    at_end = "row end: the walls ended here (stopped after the run-out)"
    m = episode_metrics(stalled(9.2, at_end))  # 0.8 m short of the canopy end: within 1 m
    assert (m["outcome"], m["row_completed"]) == ("row_end_stop", True)
    m = episode_metrics(stalled(10.4, at_end))  # 0.4 m past it
    assert (m["outcome"], m["row_completed"]) == ("row_end_stop", True)
    # The same stop 3 m short (an early row-end event) is a stall, and so is any other stop
    # at the end.
    m = episode_metrics(stalled(7.0, at_end))
    assert (m["outcome"], m["row_completed"]) == ("stalled", False)
    m = episode_metrics(stalled(9.8, "window too large; cnn center 0.50 below 0.60"))
    assert (m["outcome"], m["row_completed"]) == ("stalled", False)
    # A run-out still under way ("row end 0.4 m ahead: straight on") is not the stop.
    m = episode_metrics(stalled(9.8, "row end 0.4 m ahead: straight on at 0.30 m/s (x)"))
    assert m["row_completed"] is False
    totals = summarize([stalled(9.2, at_end), stalled(7.0, at_end)])
    assert totals["rows_completed"] == 1
    assert totals["outcomes"] == {"row_end_stop": 1, "stalled": 1}
