"""Whole-block evaluation: the :class:`~vinenav.core.block.BlockFollower` drives the
serpentine of a block world (``SimConfig.block``), episode after episode.

The follower decides from the camera and the simulated wheel odometry only; the ground
truth (which lane the robot is in, which rows it completed: ``info["rows_done"]``) only
scores the run. Episode ``i`` of a run with seed ``S`` is ``reset(seed=S + i)``. The block's
row spacing is given to the follower per episode (``reset(row_spacing_m=...)``): the
planting plan a grower knows. The metric names are the stable keys of ``vinenav sim
--block --json``.
"""

from __future__ import annotations

import json
import math
import platform
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from vinenav.config import to_mapping
from vinenav.core.block import BlockFollower
from vinenav.io.drive import drive
from vinenav.sim.config import SimConfig
from vinenav.sim.env import BLOCK_DONE, COLLISION
from vinenav.sim.evaluate import SOURCES, per_vineyard
from vinenav.sim.source import SimSource
from vinenav.sim.wrappers import EpisodeLog, EpisodeRecorder, make_env

FOLLOW = "follow_row"
#: A row's lateral figures start this far into it (the entrance's settling excluded).
SETTLE_M = 5.0


def run_block_episode(
    env: gymnasium.Env[Any, Any],
    follower: BlockFollower,
    seed: int | None,
    vineyard: str | None = None,
) -> EpisodeLog:
    """One block episode from ``reset(seed=seed)`` to its end, driven by :func:`drive`;
    ``vineyard`` (a preset) replaces the configured one for this episode."""
    recorder = env if isinstance(env, EpisodeRecorder) else EpisodeRecorder(env)

    def started(info: dict[str, Any]) -> None:
        follower.reset(row_spacing_m=float(info["row_spacing_m"]))

    options = None if vineyard is None else {"vineyard": vineyard}
    drive(SimSource(recorder, seed=seed, options=options, on_reset=started), follower)
    return recorder.episodes[-1]


def _segments(phases: list[str]) -> list[tuple[str, int, int]]:
    """Runs of follow_row and of the manoeuvre: (kind, first step, end step)."""
    out: list[tuple[str, int, int]] = []
    for i, p in enumerate(phases):
        kind = "row" if p in (FOLLOW, "") else "turn"
        if out and out[-1][0] == kind:
            out[-1] = (kind, out[-1][1], i + 1)
        else:
            out.append((kind, i, i + 1))
    return out


def _rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(v * v))) if v.size else math.nan


def expected_rows(rows: int, skip: int) -> list[int]:
    """The lanes in the order the serpentine drives them."""
    return [i * skip for i in range(rows)]


def block_metrics(log: EpisodeLog, rows: int, skip: int) -> dict[str, Any]:
    """One block episode's figures: rows in order, turns, collisions, per-row lateral."""
    want = expected_rows(rows, skip)
    done = list(log.rows_done)
    in_order = 0
    for got, exp in zip(done, want, strict=False):
        if got != exp:
            break
        in_order += 1
    t, x = log.column("t"), log.column("x")
    lat, lane = log.column("lateral"), log.column("lane")
    length = log.length_m
    segs = _segments(log.phases)
    # A turn: a manoeuvre that reached the turn phase; it succeeded when the follower found
    # the next row (a row segment follows). Its time runs from the row end to that row.
    turns = [
        (i, b, e) for i, (k, b, e) in enumerate(segs) if k == "turn" and "turn" in log.phases[b:e]
    ]
    ok = [(b, e) for i, b, e in turns if i + 1 < len(segs)]
    succeeded = len(ok)
    turn_s = [round(float(t[min(e, len(t) - 1)] - t[b]), 2) for b, e in ok]
    per_row = []
    for _, b, e in (s for s in segs if s[0] == "row"):
        inside = (x[b:e] > 0.0) & (x[b:e] < length)
        if not inside.any():
            continue
        idx = np.arange(b, e)[inside]
        start_x = x[idx[0]]
        settled = idx[np.abs(x[idx] - start_x) >= SETTLE_M]
        per_row.append(
            {
                "lane": int(np.bincount(lane[idx].astype(int) - int(lane[idx].min())).argmax())
                + int(lane[idx].min()),
                "lateral_rms_m": round(_rms(lat[idx]), 4),
                "lateral_rms_settled_m": round(_rms(lat[settled]), 4) if settled.size else None,
                "lateral_max_m": round(float(np.max(np.abs(lat[idx]))), 4),
            }
        )
    reasons = [r for r, p in zip(log.reasons, log.phases, strict=False) if p == "stopped"]
    n = max(1, len(log.sources))
    return {
        "episode": log.index,
        "seed": log.seed,
        "vineyard": log.vineyard,
        "row_length_m": round(length, 3),
        "spacing_m": round(float(log.geometry.get("spacing_m", 0.0)), 3),
        "outcome": log.outcome,
        "block_done": log.outcome == BLOCK_DONE,
        "rows_expected": want,
        "rows_done": done,
        "rows_in_order": in_order,
        "turns_needed": rows - 1,
        "turns_started": len(turns),
        "turns_succeeded": succeeded,
        "turn_time_s": turn_s,
        "collisions": int(log.outcome == COLLISION),
        "collision_with": log.collision,
        "stop_reason": reasons[-1] if reasons else None,
        "duration_s": round(float(t[-1]), 2),
        "frames": len(log.sources),
        "rows": per_row,
        "source_share": {s: round(log.sources.count(s) / n, 4) for s in SOURCES},
    }


def block_summary(per: list[dict[str, Any]]) -> dict[str, Any]:
    """Totals over block episodes (per-row lateral RMS pooled as the median and worst)."""
    rows = [r for m in per for r in m["rows"]]
    settled = [r["lateral_rms_settled_m"] for r in rows if r["lateral_rms_settled_m"] is not None]
    times = [s for m in per for s in m["turn_time_s"]]
    needed = sum(m["turns_needed"] for m in per)
    expected = sum(len(m["rows_expected"]) for m in per)
    return {
        "episodes": len(per),
        "blocks_done": sum(m["block_done"] for m in per),
        "rows_expected": expected,
        "rows_in_order": sum(m["rows_in_order"] for m in per),
        "rows_in_order_share": round(sum(m["rows_in_order"] for m in per) / max(1, expected), 4),
        "turns_needed": needed,
        "turns_succeeded": sum(m["turns_succeeded"] for m in per),
        "turns_share": round(sum(m["turns_succeeded"] for m in per) / max(1, needed), 4),
        "collisions": sum(m["collisions"] for m in per),
        "reasoned_stops": sum(m["stop_reason"] is not None for m in per),
        "stop_reasons": [m["stop_reason"] for m in per if m["stop_reason"]],
        "turn_time_median_s": round(float(np.median(times)), 2) if times else None,
        "turn_time_max_s": round(float(np.max(times)), 2) if times else None,
        "row_lateral_rms_median_m": round(float(np.median(settled)), 4) if settled else None,
        "row_lateral_rms_max_m": round(float(np.max(settled)), 4) if settled else None,
        "rows_within_0_10_m": sum(v <= 0.10 for v in settled),
        "rows_measured": len(settled),
        "outcomes": {
            o: sum(m["outcome"] == o for m in per) for o in sorted({m["outcome"] for m in per})
        },
        "by_vineyard": _block_by_vineyard(per),
    }


def _block_by_vineyard(per: list[dict[str, Any]]) -> dict[str, Any] | None:
    """Blocks, rows in order, turns and collisions per preset, when a run drove several."""

    def figures(mine: list[dict[str, Any]]) -> dict[str, Any]:
        return {
            "episodes": len(mine),
            "blocks_done": sum(m["block_done"] for m in mine),
            "rows_in_order": sum(m["rows_in_order"] for m in mine),
            "rows_expected": sum(len(m["rows_expected"]) for m in mine),
            "turns_succeeded": sum(m["turns_succeeded"] for m in mine),
            "turns_needed": sum(m["turns_needed"] for m in mine),
            "collisions": sum(m["collisions"] for m in mine),
        }

    return per_vineyard(per, figures)


@dataclass(frozen=True)
class BlockSimulation:
    figures: dict[str, Any]
    logs: list[EpisodeLog]


def simulate_block(
    follower: BlockFollower,
    sim: SimConfig,
    episodes: int,
    seed: int,
    *,
    command: str = "vinenav sim --block",
    classifier: Mapping[str, Any] | None = None,
    json_path: Path | None = None,
    report_dir: Path | None = None,
    progress: bool = True,
    vineyards: Sequence[str] = (),
) -> BlockSimulation:
    """``episodes`` block episodes of :func:`make_env` ``(sim)`` (``sim.block.rows`` > 0),
    their figures, written to ``json_path`` and the report folder when given; episode ``i``
    drives ``vineyards[i % len(vineyards)]`` when given (else the configured preset)."""
    from tqdm import tqdm

    if sim.block.rows < 1:
        raise ValueError("simulate_block needs sim.block.rows >= 1")
    start = time.perf_counter()
    rows, skip = sim.block.rows, sim.block.skip
    per: list[dict[str, Any]] = []
    with make_env(sim) as env:
        recorder = EpisodeRecorder(env)
        bar = tqdm(total=episodes, desc="sim block", unit="episode", disable=not progress)
        try:
            for i in range(episodes):
                recorder.frame_every = 5 if (report_dir is not None and i == 0) else 0
                vineyard = vineyards[i % len(vineyards)] if vineyards else None
                log = run_block_episode(recorder, follower, seed + i, vineyard)
                per.append(block_metrics(log, rows, skip))
                bar.set_postfix_str(f"{per[-1]['outcome']}, rows {per[-1]['rows_done']}")
                bar.update(1)
        finally:
            bar.close()
    logs = recorder.episodes
    figures = {
        "command": command,
        "seed": seed,
        "vineyard": list(vineyards) if vineyards else sim.vineyard,
        "block": to_mapping(sim.block),
        "follower": to_mapping(follower.config),
        "sunlight_share": sim.sensor.sunlight_share,
        "classifier": dict(classifier or {}),
        "total": block_summary(per),
        "per_episode": per,
        "wall_s": round(time.perf_counter() - start, 1),
        "machine": f"{platform.machine()} {platform.system()}, Python {platform.python_version()}",
        "sim_config": to_mapping(sim),
    }
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
    if report_dir is not None:
        from vinenav.sim.report import write_block_report

        write_block_report(logs, figures, report_dir, fps=sim.control_rate_hz / 5)
    return BlockSimulation(figures, logs)


def format_block_summary(figures: Mapping[str, Any]) -> str:
    """The few lines ``vinenav sim --block`` prints."""
    t, b = figures["total"], figures["block"]
    med = t["turn_time_median_s"]
    lat = t["row_lateral_rms_median_m"]
    lines = [
        f"{t['episodes']} block episodes of {b['rows']} rows (skip {b['skip']}, first "
        f"{b['first']}, headland {b['headland_m']:g} m), vineyard {figures['vineyard']}, "
        f"sunlight {figures['sunlight_share']:.0%}",
        f"blocks done {t['blocks_done']}/{t['episodes']}, rows in order "
        f"{t['rows_in_order']}/{t['rows_expected']}, turns {t['turns_succeeded']}/"
        f"{t['turns_needed']}, collisions {t['collisions']}, reasoned stops "
        f"{t['reasoned_stops']}",
        "turn time median "
        + ("-" if med is None else f"{med:.1f} s")
        + ", row lateral RMS median "
        + ("-" if lat is None else f"{lat:.3f} m (max {t['row_lateral_rms_max_m']:.3f} m)")
        + f", outcomes {t['outcomes']}; wall "
        f"{figures['wall_s']} s",
    ]
    for name, v in (t.get("by_vineyard") or {}).items():
        lines.append(
            f"  {name}: blocks {v['blocks_done']}/{v['episodes']}, rows in order "
            f"{v['rows_in_order']}/{v['rows_expected']}, turns {v['turns_succeeded']}/"
            f"{v['turns_needed']}, collisions {v['collisions']}"
        )
    for why in t["stop_reasons"][:5]:
        lines.append(f"stopped: {why}")
    return "\n".join(lines)
