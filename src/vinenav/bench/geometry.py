"""The "geometry" benchmark section: the planner on corridor depth it was never tuned on.

Scenes come from :mod:`vinenav.bench.corridor` (an analytic ray caster that shares no code
with the simulator or :mod:`vinenav.synthetic.scenes`), drawn with fixed seeds over: mount
height 0.3-1.2 m, pitch -8..8 deg, roll -5..5 deg, yaw -25..25 deg, lateral offset
-0.5..0.5 m, row length 5-150 m (log-uniform), row spacing 1.8-3.5 m, canopy top 0.2-2.5 m
with holes and missing vines, weeds in the lane, grade changes ahead (+-10 %), what stands at
the row end (open headland with the sky reading invalid or far, trees, a building, a
vehicle), noise 0.003-0.012 z^2, speckle, flying pixels, stereo shadows, invalid bands,
partial and full sunlight washout, and a person or a box in the path at 0.5-3 m.

Each frame goes through the planner exactly as ``vinenav window`` runs it (depth layer only,
one planner for all frames, stamp 0) with the depth stream's intrinsics (``camera.aligned:
false``: a depth PNG is the depth stream's), and is judged (:func:`judge`) against the truth:

- row end (frames with neither obstacle nor full washout): the window centre's distance to
  the truth's ``target_u`` interval; no window counts as a miss (and as off by > 80 px);
- false obstacle stop: the same frames, stopped by the obstacle check;
- missed obstacle: an obstacle in view (at least :data:`MIN_OBSTACLE_PIXELS` pixels see it)
  nearer than the stop distance the planner promises (``obstacle.near_mm``) and a moving
  command; farther ones are reported by distance, those out of view are counted apart;
- washout rejected: a fully washed frame without a window.

The planner's configuration is only read, never changed, apart from the variants compared:
the defaults, the paper's plain detector and law, and the defaults told the true mount.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

from vinenav.bench.corridor import Corridor, draw, render
from vinenav.bench.depth import paper_detector
from vinenav.core.camera import Intrinsics
from vinenav.core.planner import window_record
from vinenav.core.settings import VinenavConfig
from vinenav.factory import create_planner

DEFAULT_SCENES = 300
QUICK_SCENES = 24
DEFAULT_SEED = 13
WITHIN_PX = 40.0
OFF_PX = 80.0
#: An obstacle seen by fewer pixels than this (0.5 % of 640 x 480) is out of view (below the
#: frustum when it is low and near), not missed by the planner; such frames are counted apart.
MIN_OBSTACLE_PIXELS = 1536
#: Categories with fewer judged frames than this are left out of the worst list.
MIN_CATEGORY_FRAMES = 6

Record = dict[str, Any]


def window_config(base: VinenavConfig | None = None) -> VinenavConfig:
    """``vinenav window``'s planner on depth PNGs: depth layer only, depth intrinsics."""
    cfg = VinenavConfig() if base is None else base
    return dataclasses.replace(
        cfg,
        camera=dataclasses.replace(cfg.camera, aligned=False),
        planner=dataclasses.replace(cfg.planner, mode="depth"),
    )


def paper_config(base: VinenavConfig | None = None) -> VinenavConfig:
    """The paper's plain Algorithm 1 and its control law (no lane centring)."""
    cfg = window_config(base)
    return dataclasses.replace(
        cfg,
        detector=paper_detector(cfg.detector),
        lane=dataclasses.replace(cfg.lane, gain_rad_s_per_m=0.0),
    )


def with_true_mount(cfg: VinenavConfig, scene: Corridor) -> VinenavConfig:
    """``cfg`` told where the camera really is (what a perfect mount estimate would give)."""
    mount = dataclasses.replace(
        cfg.camera.mount,
        height_m=scene.height_m,
        pitch_deg=scene.pitch_deg,
        roll_deg=scene.roll_deg,
    )
    return dataclasses.replace(cfg, camera=dataclasses.replace(cfg.camera, mount=mount))


def scenes(n: int, seed: int = DEFAULT_SEED) -> list[Corridor]:
    """``n`` scenes from ``seed``: the same list in every run."""
    rng = np.random.default_rng(seed)
    return [draw(rng, seed * 100_000 + i) for i in range(n)]


def frame_name(i: int) -> str:
    return f"geometry_{i:04d}.png"


# ---------------------------------------------------------------------------------------------
# Judging


def window_column(window: dict[str, int]) -> float:
    """A window's centre column in pixel-centre coordinates (the truth's): columns x .. x+w-1."""
    return float(window["x"]) + window["w"] / 2.0 - 0.5


def categories(scene: dict[str, Any]) -> dict[str, str]:
    """The bins a frame is reported under (``scene`` as :meth:`Corridor.as_dict` gives it)."""

    def bin_of(value: float, edges: Sequence[float], unit: str) -> str:
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            if value < hi:
                return f"{lo:g}-{hi:g} {unit}"
        return f"{edges[-2]:g}-{edges[-1]:g} {unit}"

    end = f"sky {scene['sky']}" if scene["end"] == "open" else scene["end"]
    grade = scene["grade"]
    return {
        "row_end": end,
        "height": bin_of(scene["height_m"], (0.3, 0.45, 0.6, 0.9, 1.2), "m"),
        "yaw": bin_of(abs(scene["yaw_deg"]), (0, 10, 20, 25), "deg"),
        "offset": bin_of(abs(scene["offset_m"]), (0, 0.2, 0.35, 0.5), "m"),
        "pitch": bin_of(scene["pitch_deg"], (-8, -4, 0, 4, 8), "deg"),
        "roll": bin_of(abs(scene["roll_deg"]), (0, 2.5, 5), "deg"),
        "row_length": bin_of(scene["row_length_m"], (5, 10, 30, 150), "m"),
        "spacing": bin_of(scene["spacing_m"], (1.8, 2.4, 3.0, 3.5), "m"),
        "canopy_top": bin_of(scene["canopy_top_m"], (0.2, 0.8, 1.4, 2.5), "m"),
        "view": "over the canopy"
        if scene["canopy_top_m"] < scene["height_m"]
        else "between the canopies",
        "ground": "flat" if grade == 0 else ("uphill" if grade > 0 else "downhill"),
        "washout": scene["washout"],
        "holes": bin_of(len(scene["holes"]), (0, 8, 16, 40), ""),
    }


def judge(truth: dict[str, Any], record: Record, stop_m: float) -> dict[str, Any]:
    """One frame's outcome. ``record`` is a ``vinenav window --json`` line (window, d_px,
    command); ``stop_m`` the distance within which the planner promises to stop."""
    command = record["command"]
    window = record["window"]
    obstacle = truth["obstacle"]
    out: dict[str, Any] = {
        "kind": "washed" if truth["washed"] else ("obstacle" if obstacle else "normal"),
        "window": window is not None,
        "reason": command["reason"],
        "obstacle_stop": command["source"] == "obstacle",
        "stopped": command["linear"] == 0.0 and command["angular"] == 0.0,
    }
    if window is not None:
        lo, hi = truth["target_u"]
        col = window_column(window)
        out["error_px"] = max(lo - col, col - hi, 0.0)
    if obstacle:
        out["in_view"] = obstacle.get("pixels", MIN_OBSTACLE_PIXELS) >= MIN_OBSTACLE_PIXELS
        out["must_stop"] = obstacle["distance_m"] <= stop_m and out["in_view"]
        out["distance_m"] = obstacle["distance_m"]
    return out


def _share(hits: int, n: int) -> float:
    return hits / n if n else math.nan


def _row_end_figures(outcomes: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(outcomes)
    errors = [o.get("error_px", math.inf) for o in outcomes]
    within = sum(e <= WITHIN_PX for e in errors)
    off = sum(e > OFF_PX for e in errors)
    found = [e for e in errors if math.isfinite(e)]
    return {
        "frames": n,
        "within_40px": _share(within, n),
        "off_80px": _share(off, n),
        "no_window": _share(sum(not o["window"] for o in outcomes), n),
        "false_obstacle_stops": _share(sum(o["obstacle_stop"] for o in outcomes), n),
        "median_error_px": float(np.median(found)) if found else math.nan,
    }


def score(
    truths: Sequence[dict[str, Any]],
    records: Sequence[Record],
    scene_dicts: Sequence[dict[str, Any]],
    stop_m: float,
) -> dict[str, Any]:
    """The figures of one planner over the frames (see the module docstring)."""
    if not len(truths) == len(records) == len(scene_dicts):
        raise ValueError(
            f"{len(truths)} truths, {len(records)} records and {len(scene_dicts)} scenes"
        )
    outcomes = [judge(t, r, stop_m) for t, r in zip(truths, records, strict=True)]
    normal = [(o, s) for o, s in zip(outcomes, scene_dicts, strict=True) if o["kind"] == "normal"]
    washed = [o for o in outcomes if o["kind"] == "washed"]
    obstacles = [o for o in outcomes if o["kind"] == "obstacle"]
    near = [o for o in obstacles if o["must_stop"]]
    result: dict[str, Any] = {
        "frames": len(outcomes),
        **{k: v for k, v in _row_end_figures([o for o, _ in normal]).items() if k != "frames"},
        "normal_frames": len(normal),
        "washed_frames": len(washed),
        "washout_rejected": _share(sum(not o["window"] for o in washed), len(washed)),
        "obstacle_frames": len(obstacles),
        "obstacles_within_stop_distance": len(near),
        "obstacles_out_of_view": sum(not o["in_view"] for o in obstacles),
        "stop_distance_m": stop_m,
        "missed_obstacles": sum(not o["stopped"] for o in near),
        "obstacles_stopped": _share(sum(o["stopped"] for o in near), len(near)),
        "obstacles_stopped_by_obstacle_check": _share(
            sum(o["obstacle_stop"] for o in near), len(near)
        ),
    }
    beyond: dict[str, Any] = {}
    for lo, hi in ((stop_m, 1.5), (1.5, 3.1)):
        these = [o for o in obstacles if o["in_view"] and lo < o["distance_m"] <= hi]
        beyond[f"{lo:g}-{hi:g} m"] = {
            "frames": len(these),
            "stopped": _share(sum(o["stopped"] for o in these), len(these)),
        }
    result["obstacles_beyond_stop_distance"] = beyond
    reasons: dict[str, int] = {}
    for o, _ in normal:
        if not o["window"] or o["obstacle_stop"]:
            reasons[o["reason"]] = reasons.get(o["reason"], 0) + 1
    result["normal_frames_without_window_by_reason"] = dict(
        sorted(reasons.items(), key=lambda kv: -kv[1])
    )
    by: dict[str, dict[str, Any]] = {}
    for o, s in normal:
        for factor, label in categories(s).items():
            by.setdefault(factor, {}).setdefault(label, []).append(o)
    result["by"] = {
        factor: {label: _row_end_figures(v) for label, v in sorted(bins.items())}
        for factor, bins in by.items()
    }
    ranked = [
        {"category": f"{factor}: {label}", **fig}
        for factor, bins in result["by"].items()
        for label, fig in bins.items()
        if fig["frames"] >= MIN_CATEGORY_FRAMES
    ]
    ranked.sort(key=lambda c: (c["within_40px"], -c["off_80px"], -c["false_obstacle_stops"]))
    result["worst_categories"] = [
        f"{c['category']} ({c['frames']} frames): within 40 px {c['within_40px']:.2f}, "
        f"off > 80 px {c['off_80px']:.2f}, false obstacle stops {c['false_obstacle_stops']:.2f}"
        for c in ranked[:6]
    ]
    return result


# ---------------------------------------------------------------------------------------------
# Running the planner


Variant = Callable[[Corridor], VinenavConfig]


def variants(base: VinenavConfig | None = None) -> dict[str, Variant | VinenavConfig]:
    """Planner configurations to compare: one per run, or one per scene (a function)."""
    cfg = window_config(base)
    return {
        "defaults": cfg,
        "paper_plain": paper_config(base),
        "true_mount": lambda scene: with_true_mount(cfg, scene),
    }


def run(
    scene_list: Sequence[Corridor],
    configs: dict[str, Variant | VinenavConfig],
    intr: Intrinsics,
    progress: bool = False,
) -> dict[str, Any]:
    """Render every scene once and score each configuration on the frames."""
    cv2.setNumThreads(1)
    truths, scene_dicts = [], []
    records: dict[str, list[Record]] = {name: [] for name in configs}
    fixed = {n: create_planner(c) for n, c in configs.items() if isinstance(c, VinenavConfig)}
    for i, scene in enumerate(tqdm(scene_list, desc="geometry", disable=not progress)):
        depth, truth = render(scene, intr)
        truths.append(truth)
        scene_dicts.append(scene.as_dict())
        for name, cfg in configs.items():
            planner = fixed.get(name)
            if planner is None:
                assert not isinstance(cfg, VinenavConfig)
                planner = create_planner(cfg(scene))
            records[name].append(window_record(frame_name(i), planner.plan_still(depth)))
    stop_m = {}
    for name, cfg in configs.items():
        example = cfg if isinstance(cfg, VinenavConfig) else cfg(scene_list[0])
        stop_m[name] = example.obstacle.near_mm / 1000.0
    return {name: score(truths, records[name], scene_dicts, stop_m[name]) for name in configs}


def bench_geometry(
    n: int = DEFAULT_SCENES, seed: int = DEFAULT_SEED, quick: bool = False
) -> dict[str, Any]:
    """The ``vinenav bench`` "geometry" section."""
    if quick:
        n = min(n, QUICK_SCENES)
    cfg = window_config()
    intr = cfg.camera.depth
    figures = run(scenes(n, seed), variants(), intr, progress=True)
    return {
        "scenes": n,
        "seed": seed,
        "generator": "vinenav.bench.corridor (analytic ray caster, no code shared with the "
        "simulator or vinenav.synthetic)",
        "camera": "depth stream intrinsics (camera.aligned: false), as vinenav window on "
        "depth PNGs",
        "targets": {
            "within_40px": ">= 0.97",
            "off_80px": "<= 0.005",
            "false_obstacle_stops": "<= 0.005",
            "washout_rejected": ">= 0.99",
            "obstacles_stopped": "1.0",
        },
        **figures,
    }


# ---------------------------------------------------------------------------------------------
# The scenes as files


def write_scenes(
    out_dir: Path, n: int = DEFAULT_SCENES, seed: int = DEFAULT_SEED
) -> tuple[list[Path], Path]:
    """Write the scenes as 16-bit PNGs (mm) and their truth as ``truth.json``; return both."""
    out_dir.mkdir(parents=True, exist_ok=True)
    intr = window_config().camera.depth
    frames, paths = [], []
    for i, scene in enumerate(tqdm(scenes(n, seed), desc="write", leave=False)):
        depth, truth = render(scene, intr)
        path = out_dir / frame_name(i)
        if not cv2.imwrite(str(path), depth):
            raise OSError(f"{path}: could not be written")
        paths.append(path)
        frames.append({"file": path.name, "truth": truth, "scene": scene.as_dict()})
    truth_path = out_dir / "truth.json"
    doc = {
        "generator": "vinenav.bench.corridor",
        "seed": seed,
        "intrinsics": dataclasses.asdict(intr),
        "depth_unit": "mm, 0 = no reading",
        "columns": "pixel centres at integers (OpenCV); a window's centre is x + w / 2 - 0.5",
        "frames": frames,
    }
    truth_path.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    return paths, truth_path


def score_files(truth_path: Path, lines: Iterable[str], stop_m: float) -> dict[str, Any]:
    """Score ``vinenav window --json`` output lines against a ``truth.json``; frames are
    matched by file name, and every frame of the truth needs a line."""
    doc = json.loads(truth_path.read_text(encoding="utf-8"))
    by_name: dict[str, Record] = {}
    for line in lines:
        if line.strip():
            record = json.loads(line)
            by_name[Path(record["file"]).name] = record
    missing = [f["file"] for f in doc["frames"] if f["file"] not in by_name]
    if missing:
        raise ValueError(
            f"no window record for {len(missing)} frame(s) of {truth_path}, e.g. {missing[0]}"
        )
    frames = doc["frames"]
    return score(
        [f["truth"] for f in frames],
        [by_name[f["file"]] for f in frames],
        [f["scene"] for f in frames],
        stop_m,
    )
