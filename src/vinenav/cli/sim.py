"""``vinenav sim``: closed-loop evaluation of the planner in the MuJoCo vineyard simulator."""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from vinenav.config import ConfigError, from_mapping, read_yaml, to_mapping
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import Classifier
from vinenav.errors import UsageError


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "sim",
        help="closed-loop evaluation in the MuJoCo vineyard simulator",
        description="Drive a simulated Jackal with a D435i through procedural vineyard rows "
        "with the planner, and measure how well it follows the rows.",
    )
    p.add_argument("--episodes", type=int, default=3, help="number of episodes (default 3)")
    p.add_argument("--seed", type=int, default=0, help="episode i uses seed SEED + i (default 0)")
    p.add_argument(
        "--mode", choices=("dual", "depth", "cnn"), help="planner mode (default: config, dual)"
    )
    p.add_argument("--vineyard", metavar="PRESET", help="vineyard preset (default full_canopy)")
    p.add_argument(
        "--sunlight",
        type=float,
        metavar="SHARE",
        help="share of frames with sunlight-washed depth (0..1)",
    )
    p.add_argument(
        "--obstacle",
        nargs="?",
        const="person",
        choices=("person", "box"),
        help="put an obstacle in the lane (default kind: person)",
    )
    p.add_argument(
        "--row-length", type=float, metavar="M", help="row length in metres (default 20)"
    )
    p.add_argument("--model", help="CNN model: 'default', a path to NAME.onnx, or 'none'")
    p.add_argument("--json", type=Path, metavar="OUT", help="write the figures as JSON here")
    p.add_argument("--report", type=Path, metavar="DIR", help="write plots and an animation here")
    p.add_argument(
        "--config",
        type=Path,
        metavar="C",
        help="YAML: planner sections, plus an optional 'sim:' section",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def load_configs(path: Path | None) -> tuple[VinenavConfig, Any]:
    """The planner's and the simulator's configuration from one YAML file."""
    from vinenav.sim.config import SimConfig

    if path is None:
        return VinenavConfig(), SimConfig()
    data = dict(read_yaml(path))
    sim = data.pop("sim", None)
    try:
        return from_mapping(VinenavConfig, data), from_mapping(SimConfig, sim, prefix="sim")
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc


def _load_classifier(spec: str, mode: str) -> tuple[Classifier | None, str | None]:
    """(classifier, warning). Dual mode survives a missing model; cnn mode does not."""
    if spec == "none":
        return None, "no CNN model (model: none)"
    try:
        from vinenav.cnn.runtime import load_classifier

        clf = load_classifier(spec)
    except Exception as exc:  # noqa: BLE001 - any failure means: no backup layer
        return None, f"CNN model {spec!r} could not be loaded: {exc}"
    if clf is None:
        return None, f"CNN model {spec!r} not found"
    return clf, None


def run(args: argparse.Namespace) -> int:

    if args.episodes < 1:
        raise UsageError(f"--episodes must be at least 1, got {args.episodes}")
    if args.sunlight is not None and not 0.0 <= args.sunlight < 1.0:
        raise UsageError(f"--sunlight must be in [0, 1), got {args.sunlight}")
    vin, sim = load_configs(args.config)
    if args.mode:
        vin = replace(vin, planner=replace(vin.planner, mode=args.mode))
    if args.model:
        vin = replace(vin, planner=replace(vin.planner, model=args.model))
    from vinenav.sim.vineyard import PRESETS

    if args.vineyard and args.vineyard not in PRESETS:
        raise UsageError(f"unknown vineyard {args.vineyard!r} (known: {', '.join(PRESETS)})")
    changes: dict[str, Any] = {"camera": vin.camera}
    if args.vineyard:
        changes["vineyard"] = args.vineyard
    if args.obstacle:
        changes["obstacle"] = args.obstacle
    if args.row_length is not None:
        if not 2.0 <= args.row_length <= 200.0:
            raise UsageError(f"--row-length must be between 2 and 200 m, got {args.row_length}")
        changes["row_length_m"] = args.row_length
    if args.sunlight is not None:
        changes["sensor"] = replace(sim.sensor, sunlight_share=args.sunlight)
    sim = replace(sim, **changes)

    mode = vin.planner.mode
    classifier, warning = (None, None)
    if mode in ("dual", "cnn"):
        classifier, warning = _load_classifier(vin.planner.model, mode)
        if classifier is None and mode == "cnn":
            raise UsageError(f"--mode cnn needs a CNN model: {warning}")
    effective = "depth" if mode == "dual" and classifier is None else mode
    if warning and mode == "dual":
        print(f"WARNING: {warning}: dual mode runs DEPTH-ONLY", file=sys.stderr)

    from tqdm import tqdm

    from vinenav.core.planner import Planner
    from vinenav.sim.env import VineyardEnv
    from vinenav.sim.evaluate import episode_metrics, evaluate, summarize

    planner = Planner(vin, classifier)
    start = time.perf_counter()
    bar = tqdm(total=args.episodes, desc=f"sim {effective}", unit="episode", disable=args.quiet)

    def done(log: Any) -> None:
        m = episode_metrics(log)
        bar.set_postfix_str(f"{m['outcome']}, lateral rms {m['lateral_rms_m']:.3f} m")
        bar.update(1)

    options = {} if not sim.obstacle else {"obstacle": sim.obstacle}
    frame_every = 3 if args.report else 0
    with VineyardEnv(sim) as env:
        try:
            logs = evaluate(env, planner, args.episodes, args.seed, options, frame_every, done)
        finally:
            bar.close()
    wall = time.perf_counter() - start
    total = summarize(logs)
    per = total.pop("per_episode")
    result = {
        "command": "vinenav sim " + " ".join(sys.argv[2:])
        if sys.argv[1:2] == ["sim"]
        else "vinenav sim",
        "mode": mode,
        "mode_effective": effective,
        "classifier": {
            "model": vin.planner.model,
            "loaded": classifier is not None,
            "warning": warning,
        },
        "seed": args.seed,
        "vineyard": sim.vineyard,
        "sunlight_share": sim.sensor.sunlight_share,
        "obstacle": sim.obstacle or None,
        "total": total,
        "per_episode": per,
        "wall_s": round(wall, 1),
        "machine": f"{platform.machine()} {platform.system()}, Python {platform.python_version()}",
        "sim_config": to_mapping(replace(sim, camera=None)),
    }
    _print_summary(result)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
        print(f"figures: {args.json}")
    if args.report:
        from vinenav.sim.report import write_report

        out = write_report(logs, result, args.report, fps=sim.control_rate_hz / frame_every)
        print(f"report: {out}/ (trajectories.png, lateral.png, overlay.gif, summary.json)")
    return 0


def _print_summary(r: dict[str, Any]) -> None:
    t = r["total"]
    share = ", ".join(f"{k} {v:.0%}" for k, v in t["source_share"].items())
    print(
        f"{t['episodes']} episodes, mode {r['mode_effective']}"
        + (f" (asked: {r['mode']})" if r["mode"] != r["mode_effective"] else "")
        + f", vineyard {r['vineyard']}, sunlight {r['sunlight_share']:.0%}"
    )
    print(
        f"rows completed {t['rows_completed']}/{t['episodes']}, collisions {t['collisions']}, "
        f"outcomes {t['outcomes']}"
    )
    settled = t["lateral_rms_settled_m"]
    print(
        f"lateral RMS {t['lateral_rms_m']:.3f} m (after {t['settle_distance_m']:.0f} m: "
        + ("-" if settled is None else f"{settled:.3f} m")
        + f"), max {t['lateral_max_m']:.3f} m, heading RMS {t['heading_rms_deg']:.1f} deg"
    )
    print(f"frames by source: {share}; planner {t['planner_rate_hz']} Hz; wall {r['wall_s']} s")
    if t["obstacle_episodes"]:
        print(
            f"obstacle stops {t['obstacle_stops']}/{t['obstacle_episodes']}, "
            f"closest approach {t['min_obstacle_distance_m']} m"
        )
