"""Closed-loop evaluation: the planner drives the simulated robot, episode after episode.

Episode ``i`` of a run with seed ``S`` uses ``reset(seed=S + i)``, so runs in different
planner modes see the same vineyards, start poses and sunlight bursts. Each episode is one
:func:`vinenav.io.drive.drive` over a :class:`~vinenav.sim.source.SimSource`, recorded by an
:class:`~vinenav.sim.wrappers.EpisodeRecorder`. The metric names in :func:`episode_metrics`
and :func:`summarize` are the stable keys of ``vinenav sim --json``; :func:`simulate` is the
whole of ``vinenav sim`` after its arguments.
"""

from __future__ import annotations

import json
import math
import platform
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from vinenav.config import to_mapping
from vinenav.core.camera import CameraConfig
from vinenav.core.planner import Planner
from vinenav.core.rowend import ROW_END_STOP
from vinenav.core.settings import RowEndConfig
from vinenav.core.types import Source
from vinenav.errors import ConfigError
from vinenav.io.drive import drive
from vinenav.io.outputs import write_text
from vinenav.sim.config import SimConfig
from vinenav.sim.env import COLLISION, OBSTACLE_STOP, ROW_END
from vinenav.sim.source import SimSource
from vinenav.sim.wrappers import EpisodeLog, EpisodeRecorder, make_env, row_end_truth

SOURCES = tuple(s.value for s in Source)


def run_episode(
    env: gymnasium.Env[Any, Any],
    planner: Planner,
    seed: int | None,
    options: dict[str, Any] | None = None,
) -> EpisodeLog:
    """One episode from ``reset(seed=seed)`` to its end, driven by :func:`drive`; ``env`` is
    recorded by the :class:`EpisodeRecorder` it is (or is wrapped in here)."""
    recorder = env if isinstance(env, EpisodeRecorder) else EpisodeRecorder(env)
    drive(SimSource(recorder, seed=seed, options=options), planner)
    return recorder.episodes[-1]


def _rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(v * v))) if v.size else 0.0


#: A stop with the planner's row-end reason (:class:`vinenav.core.rowend.RunOut`) this close
#: to the canopy end, either side, reaches the row end ...
ROW_END_STOP_TOLERANCE_M = 1.0
#: ... and is scored with this outcome (the stall limit or the timeout ended the episode).
ROW_END_STOPPED = "row_end_stop"


def stopped_at_row_end(log: EpisodeLog) -> bool:
    """The episode ended with the planner stopped for the row end, at the row end. A stop
    with that reason elsewhere (an early row-end event) is not: it stays a stall."""
    if log.outcome in (ROW_END, COLLISION) or not log.reasons or not log.rows:
        return False
    if not log.reasons[-1].startswith(ROW_END_STOP + ":"):
        return False
    return abs(log.length_m - float(log.column("x")[-1])) <= ROW_END_STOP_TOLERANCE_M


#: The planner's default row-end settings (what the figures are judged by unless given).
DEFAULT_ROW_END = RowEndConfig()


def row_end_metrics(log: EpisodeLog, row_end: RowEndConfig = DEFAULT_ROW_END) -> dict[str, Any]:
    """How the planner's row-end estimate compares with the truth in one episode: how close
    the robot came to the canopy end (``reached``: within ``trigger_m``, so one event is
    due), the event (the first one: where it fired, the estimate and its error there), the
    per-frame error while the end was within ``max_range_m``, and estimates while it was
    farther (false)."""
    truth, est, event = row_end_truth(log)
    fired = np.flatnonzero(event)
    seen = ~np.isnan(est)
    near = seen & (truth <= row_end.max_range_m)
    closest = float(truth.min()) if truth.size else None
    err = est[near] - truth[near]
    first = int(fired[0]) if fired.size else None
    return {
        "closest_m": None if closest is None else round(closest, 3),
        "reached": closest is not None and closest <= row_end.trigger_m,
        "events": int(fired.size),
        "event_truth_m": None if first is None else round(float(truth[first]), 3),
        "event_estimate_m": None if first is None else round(float(est[first]), 3),
        "event_error_m": None if first is None else round(float(est[first] - truth[first]), 3),
        "frames_with_estimate": int(np.count_nonzero(near)),
        "frame_error_rms_m": round(_rms(err), 4) if err.size else None,
        "frame_error_median_m": round(float(np.median(err)), 4) if err.size else None,
        "false_frames": int(np.count_nonzero(seen & (truth > row_end.max_range_m))),
    }


def _spread(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    a = np.asarray(values, dtype=np.float64)
    return {
        "median": round(float(np.median(a)), 3),
        "mean": round(float(a.mean()), 3),
        "min": round(float(a.min()), 3),
        "max": round(float(a.max()), 3),
        "p90_abs": round(float(np.percentile(np.abs(a), 90)), 3),
    }


def row_end_summary(per: list[dict[str, Any]]) -> dict[str, Any]:
    """The row-end figures over episodes (``per``: their :func:`episode_metrics`): one
    event, ``missed`` (came within the trigger distance, no event), several events, and
    ``not_reached`` (never came that close, e.g. stopped at the start: no event due)."""
    ends = [m["row_end"] for m in per]
    errors = [e["event_error_m"] for e in ends if e["event_error_m"] is not None]
    frames = [e for e in ends if e["frame_error_rms_m"] is not None]
    n = sum(e["frames_with_estimate"] for e in frames)
    rms = (
        math.sqrt(sum(e["frame_error_rms_m"] ** 2 * e["frames_with_estimate"] for e in frames) / n)
        if n
        else None
    )
    return {
        "episodes": len(ends),
        "reached": sum(e["reached"] for e in ends),
        "one_event": sum(e["events"] == 1 for e in ends),
        "missed": sum(e["reached"] and e["events"] == 0 for e in ends),
        "several_events": sum(e["events"] > 1 for e in ends),
        "not_reached": sum(not e["reached"] and e["events"] == 0 for e in ends),
        "event_error_m": _spread(errors),
        "event_truth_m": _spread([e["event_truth_m"] for e in ends if e["events"]]),
        "frame_error_rms_m": None if rms is None else round(rms, 4),
        "false_frames": sum(e["false_frames"] for e in ends),
    }


def episode_metrics(
    log: EpisodeLog, settle_m: float = 5.0, row_end: RowEndConfig = DEFAULT_ROW_END
) -> dict[str, Any]:
    """The per-episode figures (stable JSON names)."""
    lat = log.column("lateral")
    head = log.column("heading")
    x = log.column("x")
    elapsed = log.column("elapsed")[:-1]
    n = max(1, len(log.sources))
    settled = x >= x[0] + settle_m
    planned = elapsed[elapsed > 0]
    at_end = stopped_at_row_end(log)
    return {
        "episode": log.index,
        "seed": log.seed,
        "vineyard": log.vineyard,
        "row_length_m": round(log.length_m, 3),
        "outcome": ROW_END_STOPPED if at_end else log.outcome,
        "row_completed": log.outcome == ROW_END or at_end,
        "collisions": int(log.outcome == COLLISION),
        "collision_with": log.collision,
        "obstacle": log.obstacle or None,
        "obstacle_stop": log.outcome == OBSTACLE_STOP,
        "min_obstacle_distance_m": None
        if log.min_obstacle_gap_m is None
        else round(max(0.0, log.min_obstacle_gap_m), 4),
        "distance_m": round(float(x[-1] - x[0]), 3),
        "distance_to_row_end_m": round(log.length_m - float(x[-1]), 3),
        "duration_s": round(float(log.column("t")[-1]), 3),
        "frames": len(log.sources),
        "lateral_rms_m": round(_rms(lat), 4),
        "lateral_max_m": round(float(np.max(np.abs(lat))), 4),
        "lateral_rms_settled_m": round(_rms(lat[settled]), 4) if settled.any() else None,
        "lateral_max_settled_m": _max_abs(lat[settled]),
        "lateral_max_cnn_m": _max_abs(lat[:-1][_is_cnn(log.sources)]),
        "heading_rms_deg": round(math.degrees(_rms(head)), 3),
        "source_share": {s: round(log.sources.count(s) / n, 4) for s in SOURCES},
        "sunlight_frame_share": round(float(log.column("sunlight")[:-1].mean()) if n else 0.0, 4),
        "planner_rate_hz": round(1.0 / float(planned.mean()), 1) if planned.size else None,
        "row_end": row_end_metrics(log, row_end),
    }


def _max_abs(v: np.ndarray) -> float | None:
    """The largest |v|, None for no frames."""
    return round(float(np.max(np.abs(v))), 4) if v.size else None


def _is_cnn(sources: Sequence[str]) -> np.ndarray:
    """Which frames the CNN backup drove (the lateral offset at the frame it planned)."""
    return np.asarray([s == Source.CNN.value for s in sources], dtype=bool)


def summarize(
    logs: list[EpisodeLog], settle_m: float = 5.0, row_end: RowEndConfig = DEFAULT_ROW_END
) -> dict[str, Any]:
    """Totals over all episodes; errors are pooled over every frame of every episode."""
    per = [episode_metrics(lg, settle_m, row_end) for lg in logs]
    lat = np.concatenate([lg.column("lateral") for lg in logs]) if logs else np.zeros(0)
    head = np.concatenate([lg.column("heading") for lg in logs]) if logs else np.zeros(0)
    settled = (
        np.concatenate(
            [lg.column("lateral")[lg.column("x") >= lg.column("x")[0] + settle_m] for lg in logs]
        )
        if logs
        else np.zeros(0)
    )
    sources = [s for lg in logs for s in lg.sources]
    elapsed = np.concatenate([lg.column("elapsed")[:-1] for lg in logs]) if logs else np.zeros(0)
    elapsed = elapsed[elapsed > 0]
    gaps = [lg.min_obstacle_gap_m for lg in logs if lg.min_obstacle_gap_m is not None]
    with_obstacle = [m for m in per if m["obstacle"]]
    n = max(1, len(sources))
    return {
        "episodes": len(logs),
        "rows_completed": sum(m["row_completed"] for m in per),
        "row_completed_share": round(sum(m["row_completed"] for m in per) / max(1, len(per)), 4),
        "collisions": sum(m["collisions"] for m in per),
        "outcomes": {
            o: sum(m["outcome"] == o for m in per) for o in sorted({m["outcome"] for m in per})
        },
        "lateral_rms_m": round(_rms(lat), 4),
        "lateral_max_m": round(float(np.max(np.abs(lat))), 4) if lat.size else 0.0,
        "lateral_rms_settled_m": round(_rms(settled), 4) if settled.size else None,
        # The start pose is off by up to sim.start_offset_m: the worst case once settled,
        # and the worst while the backup drove, say how far the planner itself lets it drift.
        "lateral_max_settled_m": _max_abs(settled),
        "lateral_max_cnn_m": _worst([m["lateral_max_cnn_m"] for m in per]),
        "settle_distance_m": settle_m,
        "heading_rms_deg": round(math.degrees(_rms(head)), 3),
        "source_share": {s: round(sources.count(s) / n, 4) for s in SOURCES},
        "obstacle_episodes": len(with_obstacle),
        "obstacle_stops": sum(m["obstacle_stop"] for m in with_obstacle),
        "min_obstacle_distance_m": round(max(0.0, min(gaps)), 4) if gaps else None,
        "planner_rate_hz": round(1.0 / float(elapsed.mean()), 1) if elapsed.size else None,
        "frames": len(sources),
        "row_end": row_end_summary(per),
        "by_vineyard": _by_vineyard(per),
        "per_episode": per,
    }


def _worst(values: list[float | None]) -> float | None:
    known = [v for v in values if v is not None]
    return max(known) if known else None


def per_vineyard(
    per: list[dict[str, Any]], figures: Callable[[list[dict[str, Any]]], dict[str, Any]]
) -> dict[str, Any] | None:
    """``figures`` of each preset's episodes, when a run drove several (None: one preset)."""
    names = sorted({m["vineyard"] for m in per})
    if len(names) < 2:
        return None
    return {name: figures([m for m in per if m["vineyard"] == name]) for name in names}


def _by_vineyard(per: list[dict[str, Any]]) -> dict[str, Any] | None:
    """Rows completed and the row-end figures per preset, when a run drove several."""

    def figures(mine: list[dict[str, Any]]) -> dict[str, Any]:
        return {
            "episodes": len(mine),
            "rows_completed": sum(m["row_completed"] for m in mine),
            "collisions": sum(m["collisions"] for m in mine),
            "lateral_max_settled_m": _worst([m["lateral_max_settled_m"] for m in mine]),
            "lateral_max_cnn_m": _worst([m["lateral_max_cnn_m"] for m in mine]),
            "cnn_share": round(float(np.mean([m["source_share"]["cnn"] for m in mine])), 4),
            "row_end": row_end_summary(mine),
        }

    return per_vineyard(per, figures)


def evaluate(
    env: gymnasium.Env[Any, Any],
    planner: Planner,
    episodes: int,
    seed: int,
    options: dict[str, Any] | None = None,
    frames_of_first: int = 0,
    on_episode: Callable[[EpisodeLog], None] | None = None,
    vineyards: Sequence[str] = (),
) -> list[EpisodeLog]:
    """Run ``episodes`` episodes with seeds ``seed, seed + 1, ...``; ``frames_of_first`` > 0
    keeps an overlay picture of every that many steps of the first episode; episode ``i``
    drives ``vineyards[i % len(vineyards)]`` when given (else the configured preset)."""
    if episodes < 1:
        raise ConfigError(f"episodes must be at least 1, got {episodes}")
    recorder = EpisodeRecorder(env)
    for i in range(episodes):
        recorder.frame_every = frames_of_first if i == 0 else 0
        opts = options
        if vineyards:
            opts = {**(options or {}), "vineyard": vineyards[i % len(vineyards)]}
        log = run_episode(recorder, planner, seed + i, opts)
        if on_episode is not None:
            on_episode(log)
    return recorder.episodes


@dataclass(frozen=True)
class Simulation:
    """A finished ``vinenav sim`` run: the figures (its JSON) and the recorded episodes."""

    figures: dict[str, Any]
    logs: list[EpisodeLog]
    json_path: Path | None = None
    report_dir: Path | None = None


def simulate(
    planner: Planner,
    sim: SimConfig,
    episodes: int,
    seed: int,
    *,
    mode: str,
    mode_effective: str,
    classifier: Mapping[str, Any],
    command: str = "vinenav sim",
    planner_camera: CameraConfig | None = None,
    camera_warning: str | None = None,
    json_path: Path | None = None,
    report_dir: Path | None = None,
    progress: bool = True,
    vineyards: Sequence[str] = (),
) -> Simulation:
    """Evaluate ``planner`` on ``episodes`` episodes of :func:`make_env` ``(sim)`` (cycling
    through ``vineyards`` when given), assemble the figures, and write them to
    ``json_path`` and the report folder when given."""
    from tqdm import tqdm

    start = time.perf_counter()
    bar = tqdm(total=episodes, desc=f"sim {mode_effective}", unit="episode", disable=not progress)

    def done(log: EpisodeLog) -> None:
        m = episode_metrics(log)
        bar.set_postfix_str(f"{m['outcome']}, lateral rms {m['lateral_rms_m']:.3f} m")
        bar.update(1)

    options = {} if not sim.obstacle else {"obstacle": sim.obstacle}
    frame_every = 3 if report_dir is not None else 0
    with make_env(sim) as env:
        try:
            logs = evaluate(env, planner, episodes, seed, options, frame_every, done, vineyards)
        finally:
            bar.close()
    wall = time.perf_counter() - start
    total = summarize(logs, row_end=planner.config.row_end)
    total["row_end"]["trigger_m"] = planner.config.row_end.trigger_m
    per = total.pop("per_episode")
    figures = {
        "command": command,
        "mode": mode,
        "mode_effective": mode_effective,
        "classifier": dict(classifier),
        "seed": seed,
        "vineyard": list(vineyards) if vineyards else sim.vineyard,
        "sunlight_share": sim.sensor.sunlight_share,
        "obstacle": sim.obstacle or None,
        "total": total,
        "per_episode": per,
        "wall_s": round(wall, 1),
        "machine": f"{platform.machine()} {platform.system()}, Python {platform.python_version()}",
        "sim_config": to_mapping(sim),
        # What the planner believes its camera is; differs from sim_config.camera only when
        # the file sets sim.camera (camera_warning then says how).
        "planner_camera": to_mapping(planner_camera if planner_camera is not None else sim.camera),
        "camera_warning": camera_warning,
    }
    if json_path is not None:
        # Temporary name, then rename (vinenav.io.outputs); `vinenav sim` claimed the path.
        write_text(json_path, json.dumps(figures, indent=2) + "\n", overwrite=True)
    if report_dir is not None:
        from vinenav.sim.report import write_report

        write_report(logs, figures, report_dir, fps=sim.control_rate_hz / frame_every)
    return Simulation(figures, logs, json_path, report_dir)


def _washed_text(per: list[dict[str, Any]], asked: float) -> str:
    """The share of frames that were washed out, where sunlight was asked for: bursts longer
    than a short row reach less than the share asked (a row may end before its first burst)."""
    frames = sum(m["frames"] for m in per)
    if asked <= 0 or frames == 0:
        return ""
    washed = sum(m["sunlight_frame_share"] * m["frames"] for m in per) / frames
    return f" (washed out: {washed:.0%} of frames)"


def format_summary(figures: Mapping[str, Any]) -> str:
    """The few lines ``vinenav sim`` prints about a run."""
    r, t = figures, figures["total"]
    share = ", ".join(f"{k} {v:.0%}" for k, v in t["source_share"].items())
    lines = [
        f"{t['episodes']} episodes, mode {r['mode_effective']}"
        + (f" (asked: {r['mode']})" if r["mode"] != r["mode_effective"] else "")
        + f", vineyard {r['vineyard']}, sunlight {r['sunlight_share']:.0%}"
        + _washed_text(r.get("per_episode") or t.get("per_episode") or [], r["sunlight_share"]),
        f"rows completed {t['rows_completed']}/{t['episodes']}, collisions {t['collisions']}, "
        f"outcomes {t['outcomes']}",
    ]
    settled = t["lateral_rms_settled_m"]
    lines.append(
        f"lateral RMS {t['lateral_rms_m']:.3f} m (after {t['settle_distance_m']:.0f} m: "
        + ("-" if settled is None else f"{settled:.3f} m")
        + f"), max {t['lateral_max_m']:.3f} m ("
        + _m(t["lateral_max_settled_m"])
        + " after, "
        + _m(t["lateral_max_cnn_m"])
        + f" on CNN frames), heading RMS {t['heading_rms_deg']:.1f} deg"
    )
    lines.append(
        f"frames by source: {share}; planner {t['planner_rate_hz']} Hz; wall {r['wall_s']} s"
    )
    if r["mode_effective"] != r["mode"]:
        lines.append(f"DEPTH-ONLY: {r['classifier']['warning']}")
    if r.get("camera_warning"):
        lines.append(f"WARNING: {r['camera_warning']}")
    lines.append(row_end_line(t["row_end"]))
    if t["obstacle_episodes"]:
        lines.append(
            f"obstacle stops {t['obstacle_stops']}/{t['obstacle_episodes']}, "
            f"closest approach {t['min_obstacle_distance_m']} m"
        )
    return "\n".join(lines)


def _m(v: float | None) -> str:
    return "-" if v is None else f"{v:.3f} m"


def row_end_line(r: Mapping[str, Any]) -> str:
    """The row-end figures in one line: events per episode, the error at the event and
    where it fired."""
    text = (
        f"row end: one event in {r['one_event']}/{r['episodes']} episodes (missed "
        f"{r['missed']}, several {r['several_events']}, end not reached {r['not_reached']})"
    )
    err, at = r["event_error_m"], r["event_truth_m"]
    if err is not None and at is not None:
        text += (
            f"; estimate at the event {err['median']:+.2f} m off (median, |error| p90 "
            f"{err['p90_abs']:.2f} m), fired {at['median']:.2f} m before the end "
            f"({at['min']:.2f}-{at['max']:.2f} m)"
        )
    return text
