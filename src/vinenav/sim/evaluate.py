"""Closed-loop evaluation: the planner drives the simulated robot, episode after episode.

Episode ``i`` of a run with seed ``S`` uses ``reset(seed=S + i)``, so runs in different
planner modes see the same vineyards, start poses and sunlight bursts. The metric names in
:func:`episode_metrics` and :func:`summarize` are the stable keys of ``vinenav sim --json``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import cv2
import numpy as np

from vinenav.core.types import Command, Source
from vinenav.errors import ConfigError
from vinenav.sim.env import COLLISION, OBSTACLE_STOP, ROW_END, VineyardEnv

SOURCES = tuple(s.value for s in Source)


class PlannerLike(Protocol):
    """What the evaluation needs from :class:`vinenav.core.planner.Planner`."""

    def reset(self) -> None: ...

    def step(
        self, depth: np.ndarray, rgb: np.ndarray | None = None, stamp_s: float | None = None
    ) -> Command: ...


@dataclass
class EpisodeLog:
    """Everything recorded while one episode ran."""

    index: int
    seed: int
    vineyard: str
    length_m: float
    obstacle: str
    rows: list[tuple[float, ...]] = field(default_factory=list)  # see COLUMNS
    sources: list[str] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)
    outcome: str = ""
    collision: str | None = None
    min_obstacle_gap_m: float | None = None
    frames: list[np.ndarray] = field(default_factory=list)
    geometry: dict[str, Any] = field(default_factory=dict)

    COLUMNS = (
        "t",
        "x",
        "y",
        "yaw",
        "lateral",
        "heading",
        "linear",
        "angular",
        "elapsed",
        "sunlight",
    )

    def column(self, name: str) -> np.ndarray:
        i = self.COLUMNS.index(name)
        return np.array([r[i] for r in self.rows], dtype=np.float64)


def overlay_frame(
    rgb: np.ndarray, depth: np.ndarray, cmd: Command, max_depth_mm: int
) -> np.ndarray:
    """Colour | depth with the window and the command, small (for the animation)."""
    from vinenav.viz.overlay import draw_overlay

    left = draw_overlay(depth, cmd, max_depth_mm, rgb=rgb)
    right = draw_overlay(depth, cmd, max_depth_mm)
    both = np.hstack([left, right])
    h, w = both.shape[:2]
    # 40 % size keeps the animation small; the depth speckle compresses badly in a GIF.
    return cv2.resize(both, (w * 2 // 5, h * 2 // 5), interpolation=cv2.INTER_AREA)


def run_episode(
    env: VineyardEnv,
    planner: PlannerLike,
    index: int,
    seed: int,
    options: dict[str, Any] | None = None,
    frame_every: int = 0,
    max_frames: int = 80,
) -> EpisodeLog:
    """One episode from ``reset(seed=seed)`` to its end; ``frame_every`` > 0 keeps overlays."""
    obs, info = env.reset(seed=seed, options=options)
    vy = env.vineyard
    assert vy is not None
    planner.reset()
    log = EpisodeLog(
        index, seed, vy.style.name, vy.length_m, ",".join(o.kind for o in vy.obstacles)
    )
    log.geometry = _geometry(env)
    max_mm = env.config.camera.max_depth_mm
    while True:
        cmd = planner.step(obs["depth"], obs["rgb"], stamp_s=info["time_s"])
        if frame_every and env.steps % frame_every == 0 and len(log.frames) < max_frames:
            log.frames.append(overlay_frame(obs["rgb"], obs["depth"], cmd, max_mm))
        x, y, yaw = info["pose"]
        log.rows.append(
            (
                info["time_s"],
                x,
                y,
                yaw,
                info["lateral_offset_m"],
                info["heading_error_rad"],
                cmd.linear_m_s,
                cmd.angular_rad_s,
                cmd.elapsed_s,
                1.0 if info["sunlight"] else 0.0,
            )
        )
        log.sources.append(cmd.source.value)
        log.reasons.append(cmd.reason)
        obs, _, terminated, truncated, info = env.step(cmd)
        if terminated or truncated:
            break
    x, y, yaw = info["pose"]
    # The final pose closes the trajectory (no command is planned from it).
    log.rows.append(
        (info["time_s"], x, y, yaw, info["lateral_offset_m"], info["heading_error_rad"], 0, 0, 0, 0)
    )
    log.outcome = info["outcome"]
    log.collision = info["collision"]
    log.min_obstacle_gap_m = env.min_obstacle_gap_m
    return log


def _geometry(env: VineyardEnv) -> dict[str, Any]:
    vy = env.vineyard
    assert vy is not None
    xs = np.linspace(0.0, vy.length_m, 200)
    return {
        "circles": vy.circles.copy(),
        "kinds": vy.circle_kind.copy(),
        "centerline": np.stack([xs, np.asarray(vy.centerline_y(xs))], axis=1),
        "obstacles": [(o.kind, o.x, o.y, o.size) for o in vy.obstacles],
        "spacing_m": vy.spacing_m,
    }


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
    env: VineyardEnv,
    planner: PlannerLike,
    episodes: int,
    seed: int,
    options: dict[str, Any] | None = None,
    frames_of_first: int = 0,
    on_episode: Callable[[EpisodeLog], None] | None = None,
) -> list[EpisodeLog]:
    """Run ``episodes`` episodes with seeds ``seed, seed + 1, ...``."""
    if episodes < 1:
        raise ConfigError(f"episodes must be at least 1, got {episodes}")
    logs = []
    for i in range(episodes):
        log = run_episode(
            env, planner, i, seed + i, options, frame_every=frames_of_first if i == 0 else 0
        )
        logs.append(log)
        if on_episode is not None:
            on_episode(log)
    return logs
