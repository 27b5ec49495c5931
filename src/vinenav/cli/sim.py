"""``vinenav sim``: closed-loop evaluation of the planner in the MuJoCo vineyard simulator."""

from __future__ import annotations

import argparse
import json
import logging
import platform
import sys
import time
from pathlib import Path
from typing import Any

from vinenav.cli.options import add_config_options, load_sections
from vinenav.config import Loaded, to_mapping
from vinenav.errors import UsageError

logger = logging.getLogger(__name__)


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
    add_config_options(p, "the planner sections and 'sim:'")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def load_settings(args: argparse.Namespace) -> Loaded:
    """The planner's and the simulator's sections from ``--config``, this command's flags
    on top (as dotted keys, so the dataclasses' limits apply), then ``--set``."""
    flags: list[tuple[str, Any]] = []
    for key, value in (
        ("planner.mode", args.mode),
        ("planner.model", args.model),
        ("sim.vineyard", args.vineyard),
        ("sim.obstacle", args.obstacle),
        ("sim.row_length_m", args.row_length),
        ("sim.sensor.sunlight_share", args.sunlight),
    ):
        if value is not None:
            flags.append((key, value))
    return load_sections(args, ["planner", "sim"], flags)


def run(args: argparse.Namespace) -> int:
    from vinenav.factory import create_planner
    from vinenav.sim.config import simulated_camera

    if args.episodes < 1:
        raise UsageError(f"--episodes must be at least 1, got {args.episodes}")
    settings = load_settings(args)
    vin = settings["planner"]
    sim, camera_warning = simulated_camera(
        settings["sim"], vin.camera, settings.gives("sim.camera")
    )
    if camera_warning:
        logger.warning("%s", camera_warning)

    mode = vin.planner.mode
    # An experiment may go on without its backup layer, but says so: dual mode drives
    # depth-only; cnn mode has nothing to drive with and refuses.
    planner = create_planner(vin, on_missing_model="raise" if mode == "cnn" else "depth")
    effective = "depth" if planner.classifier is None and mode == "dual" else planner.mode
    warning = planner.model_problem
    if mode == "dual" and planner.classifier is None and warning is None:
        warning = f"no CNN model (model: {vin.planner.model})"
    if warning and planner.model_problem is None:  # the factory has said it already
        logger.warning("%s: dual mode runs DEPTH-ONLY", warning)

    from tqdm import tqdm

    from vinenav.sim.env import VineyardEnv
    from vinenav.sim.evaluate import episode_metrics, evaluate, summarize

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
            "loaded": planner.classifier is not None,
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
        "sim_config": to_mapping(sim),
        "planner_camera": to_mapping(vin.camera),
        "camera_warning": camera_warning,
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
    if r["mode_effective"] != r["mode"]:
        print(f"DEPTH-ONLY: {r['classifier']['warning']}")
    if r["camera_warning"]:
        print(f"WARNING: {r['camera_warning']}")
    if t["obstacle_episodes"]:
        print(
            f"obstacle stops {t['obstacle_stops']}/{t['obstacle_episodes']}, "
            f"closest approach {t['min_obstacle_distance_m']} m"
        )
