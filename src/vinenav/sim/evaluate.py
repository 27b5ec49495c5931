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
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from vinenav.config import to_mapping
from vinenav.core.camera import CameraConfig
from vinenav.core.planner import Planner
from vinenav.core.types import Source
from vinenav.errors import ConfigError
from vinenav.io.drive import drive
from vinenav.io.outputs import write_text
from vinenav.sim.config import SimConfig
from vinenav.sim.env import COLLISION, OBSTACLE_STOP, ROW_END
from vinenav.sim.source import SimSource
from vinenav.sim.wrappers import EpisodeLog, EpisodeRecorder, make_env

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


def episode_metrics(log: EpisodeLog, settle_m: float = 5.0) -> dict[str, Any]:
    """The per-episode figures (stable JSON names)."""
    lat = log.column("lateral")
    head = log.column("heading")
    x = log.column("x")
    elapsed = log.column("elapsed")[:-1]
    n = max(1, len(log.sources))
    settled = x >= x[0] + settle_m
    planned = elapsed[elapsed > 0]
    return {
        "episode": log.index,
        "seed": log.seed,
        "vineyard": log.vineyard,
        "row_length_m": round(log.length_m, 3),
        "outcome": log.outcome,
        "row_completed": log.outcome == ROW_END,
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
        "heading_rms_deg": round(math.degrees(_rms(head)), 3),
        "source_share": {s: round(log.sources.count(s) / n, 4) for s in SOURCES},
        "sunlight_frame_share": round(float(log.column("sunlight")[:-1].mean()) if n else 0.0, 4),
        "planner_rate_hz": round(1.0 / float(planned.mean()), 1) if planned.size else None,
    }


def summarize(logs: list[EpisodeLog], settle_m: float = 5.0) -> dict[str, Any]:
    """Totals over all episodes; errors are pooled over every frame of every episode."""
    per = [episode_metrics(lg, settle_m) for lg in logs]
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
        "settle_distance_m": settle_m,
        "heading_rms_deg": round(math.degrees(_rms(head)), 3),
        "source_share": {s: round(sources.count(s) / n, 4) for s in SOURCES},
        "obstacle_episodes": len(with_obstacle),
        "obstacle_stops": sum(m["obstacle_stop"] for m in with_obstacle),
        "min_obstacle_distance_m": round(max(0.0, min(gaps)), 4) if gaps else None,
        "planner_rate_hz": round(1.0 / float(elapsed.mean()), 1) if elapsed.size else None,
        "frames": len(sources),
        "per_episode": per,
    }


def evaluate(
    env: gymnasium.Env[Any, Any],
    planner: Planner,
    episodes: int,
    seed: int,
    options: dict[str, Any] | None = None,
    frames_of_first: int = 0,
    on_episode: Callable[[EpisodeLog], None] | None = None,
) -> list[EpisodeLog]:
    """Run ``episodes`` episodes with seeds ``seed, seed + 1, ...``; ``frames_of_first`` > 0
    keeps an overlay picture of every that many steps of the first episode."""
    if episodes < 1:
        raise ConfigError(f"episodes must be at least 1, got {episodes}")
    recorder = EpisodeRecorder(env)
    for i in range(episodes):
        recorder.frame_every = frames_of_first if i == 0 else 0
        log = run_episode(recorder, planner, seed + i, options)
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
) -> Simulation:
    """Evaluate ``planner`` on ``episodes`` episodes of :func:`make_env` ``(sim)``, assemble
    the figures, and write them to ``json_path`` and the report folder when given."""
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
            logs = evaluate(env, planner, episodes, seed, options, frame_every, done)
        finally:
            bar.close()
    wall = time.perf_counter() - start
    total = summarize(logs)
    per = total.pop("per_episode")
    figures = {
        "command": command,
        "mode": mode,
        "mode_effective": mode_effective,
        "classifier": dict(classifier),
        "seed": seed,
        "vineyard": sim.vineyard,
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


def format_summary(figures: Mapping[str, Any]) -> str:
    """The few lines ``vinenav sim`` prints about a run."""
    r, t = figures, figures["total"]
    share = ", ".join(f"{k} {v:.0%}" for k, v in t["source_share"].items())
    lines = [
        f"{t['episodes']} episodes, mode {r['mode_effective']}"
        + (f" (asked: {r['mode']})" if r["mode"] != r["mode_effective"] else "")
        + f", vineyard {r['vineyard']}, sunlight {r['sunlight_share']:.0%}",
        f"rows completed {t['rows_completed']}/{t['episodes']}, collisions {t['collisions']}, "
        f"outcomes {t['outcomes']}",
    ]
    settled = t["lateral_rms_settled_m"]
    lines.append(
        f"lateral RMS {t['lateral_rms_m']:.3f} m (after {t['settle_distance_m']:.0f} m: "
        + ("-" if settled is None else f"{settled:.3f} m")
        + f"), max {t['lateral_max_m']:.3f} m, heading RMS {t['heading_rms_deg']:.1f} deg"
    )
    lines.append(
        f"frames by source: {share}; planner {t['planner_rate_hz']} Hz; wall {r['wall_s']} s"
    )
    if r["mode_effective"] != r["mode"]:
        lines.append(f"DEPTH-ONLY: {r['classifier']['warning']}")
    if r.get("camera_warning"):
        lines.append(f"WARNING: {r['camera_warning']}")
    if t["obstacle_episodes"]:
        lines.append(
            f"obstacle stops {t['obstacle_stops']}/{t['obstacle_episodes']}, "
            f"closest approach {t['min_obstacle_distance_m']} m"
        )
    return "\n".join(lines)
