"""``vinenav sim``: closed-loop evaluation of the planner in the MuJoCo vineyard simulator."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from vinenav.config import ConfigError, from_mapping, read_yaml
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import Classifier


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
    from vinenav.cli.main import CliError

    if args.episodes < 1:
        raise CliError(f"--episodes must be at least 1, got {args.episodes}")
    if args.sunlight is not None and not 0.0 <= args.sunlight < 1.0:
        raise CliError(f"--sunlight must be in [0, 1), got {args.sunlight}")
    vin, sim = load_configs(args.config)
    if args.mode:
        vin = replace(vin, planner=replace(vin.planner, mode=args.mode))
    if args.model:
        vin = replace(vin, planner=replace(vin.planner, model=args.model))
    from vinenav.sim.vineyard import PRESETS

    if args.vineyard and args.vineyard not in PRESETS:
        raise CliError(f"unknown vineyard {args.vineyard!r} (known: {', '.join(PRESETS)})")
    changes: dict[str, Any] = {"camera": vin.camera}
    if args.vineyard:
        changes["vineyard"] = args.vineyard
    if args.obstacle:
        changes["obstacle"] = args.obstacle
    if args.row_length is not None:
        if not 2.0 <= args.row_length <= 200.0:
            raise CliError(f"--row-length must be between 2 and 200 m, got {args.row_length}")
        changes["row_length_m"] = args.row_length
    if args.sunlight is not None:
        changes["sensor"] = replace(sim.sensor, sunlight_share=args.sunlight)
    sim = replace(sim, **changes)

    mode = vin.planner.mode
    classifier, warning = (None, None)
    if mode in ("dual", "cnn"):
        classifier, warning = _load_classifier(vin.planner.model, mode)
        if classifier is None and mode == "cnn":
            raise CliError(f"--mode cnn needs a CNN model: {warning}")
    effective = "depth" if mode == "dual" and classifier is None else mode
    if warning and mode == "dual":
        print(f"WARNING: {warning}: dual mode runs DEPTH-ONLY", file=sys.stderr)

    from vinenav.core.planner import Planner
    from vinenav.sim.evaluate import format_summary, simulate

    planner = Planner(vin, classifier)
    result = simulate(
        planner,
        sim,
        args.episodes,
        args.seed,
        mode=mode,
        mode_effective=effective,
        classifier={
            "model": vin.planner.model,
            "loaded": classifier is not None,
            "warning": warning,
        },
        command="vinenav sim " + " ".join(sys.argv[2:])
        if sys.argv[1:2] == ["sim"]
        else "vinenav sim",
        json_path=args.json,
        report_dir=args.report,
        progress=not args.quiet,
    )
    print(format_summary(result.figures))
    if args.json:
        print(f"figures: {args.json}")
    if args.report:
        print(f"report: {args.report}/ (trajectories.png, lateral.png, overlay.gif, summary.json)")
    return 0
