"""``vinenav sim``: closed-loop evaluation of the planner in the MuJoCo vineyard simulator."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any

from vinenav.cli.options import (
    add_config_options,
    add_overwrite_option,
    add_runtime_options,
    load_sections,
    runtime_flags,
)
from vinenav.config import Loaded
from vinenav.errors import UsageError

logger = logging.getLogger(__name__)

#: ``--vineyard all``: the episodes cycle through every preset.
ALL_PRESETS = "all"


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
    p.add_argument(
        "--vineyard",
        metavar="PRESET",
        help="vineyard preset (default full_canopy); 'all': episode i drives the i-th preset, "
        "in turn, and the figures are also given per preset",
    )
    p.add_argument(
        "--sunlight",
        type=float,
        metavar="SHARE",
        help="share of frames with sunlight-washed depth (0..1)",
    )
    p.add_argument(
        "--sunlight-burst-frames",
        type=int,
        metavar="N",
        help="with --sunlight: the depth is washed out in bursts of exactly N consecutive "
        "frames (N / control rate seconds), the shade between them random with the mean that "
        "keeps the share (default: random bursts of mean length sim.sensor.sunlight_burst_frames)",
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
    p.add_argument(
        "--block",
        type=int,
        metavar="ROWS",
        help="drive a whole block of ROWS rows (serpentine, headland turns) with the block "
        "follower; the block's other keys are the config's block: section",
    )
    p.add_argument(
        "--skip", type=int, metavar="K", help="with --block: each turn goes K lanes over (1)"
    )
    p.add_argument(
        "--first", choices=("left", "right"), help="with --block: the first turn's side (left)"
    )
    p.add_argument(
        "--headland-m", type=float, metavar="M", help="with --block: headland depth, 4-8 m (5)"
    )
    p.add_argument(
        "--through-ros2",
        action="store_true",
        help="with --block: drive the block through a real vinenav ROS 2 node process "
        "(vinenav.sim.ros_bridge: frames, camera_info and odometry out, cmd_vel back, in "
        "lockstep); each episode runs to the node's done (sim.block.end: stop)",
    )
    p.add_argument("--model", help="CNN model: 'default', a path to NAME.onnx, or 'none'")
    add_runtime_options(p)
    p.add_argument("--json", type=Path, metavar="OUT", help="write the figures as JSON here")
    p.add_argument("--report", type=Path, metavar="DIR", help="write plots and an animation here")
    add_overwrite_option(p)
    add_config_options(p, "the planner sections and 'sim:'")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def load_settings(args: argparse.Namespace) -> Loaded:
    """The planner's and the simulator's sections from ``--config``, this command's flags
    on top (as dotted keys, so the dataclasses' limits apply), then ``--set``."""
    from vinenav.sim.vineyard import PRESETS

    if args.vineyard is not None and args.vineyard not in (*PRESETS, ALL_PRESETS):
        names = ", ".join(repr(name) for name in (*PRESETS, ALL_PRESETS))
        raise UsageError(f"--vineyard {args.vineyard!r} is not one of {names}")
    flags: list[tuple[str, Any]] = []
    for key, value in (
        ("planner.mode", args.mode),
        ("planner.model", args.model),
        ("sim.vineyard", None if args.vineyard == ALL_PRESETS else args.vineyard),
        ("sim.obstacle", args.obstacle),
        ("sim.row_length_m", args.row_length),
        ("sim.sensor.sunlight_share", args.sunlight),
        ("sim.sensor.sunlight_burst_frames", args.sunlight_burst_frames),
        ("sim.sensor.sunlight_fixed_bursts", None if args.sunlight_burst_frames is None else True),
        ("block.rows", args.block),
        ("block.skip", args.skip),
        ("block.first", args.first),
        ("block.headland_m", args.headland_m),
    ):
        if value is not None:
            flags.append((key, value))
    if getattr(args, "through_ros2", False):  # --set sim.block.end=last_row still wins
        flags.append(("sim.block.end", "stop"))
    return load_sections(args, ["planner", "sim"], flags + runtime_flags(args))


def run(args: argparse.Namespace) -> int:
    from vinenav.factory import create_planner
    from vinenav.io.outputs import claim_outputs
    from vinenav.sim.config import simulated_camera
    from vinenav.sim.report import BLOCK_REPORT_FILES, REPORT_FILES
    from vinenav.sim.vineyard import PRESETS

    if args.episodes < 1:
        raise UsageError(f"--episodes must be at least 1, got {args.episodes}")
    if args.block is None:
        given = [
            f
            for f, v in (
                ("--skip", args.skip),
                ("--first", args.first),
                ("--headland-m", args.headland_m),
            )
            if v is not None
        ]
        if given:
            raise UsageError(f"{given[0]} needs --block ROWS")
    elif args.block < 1:
        raise UsageError(f"--block must be at least 1 row, got {args.block}")
    elif args.obstacle:
        raise UsageError("--obstacle is for single rows: a block run has none")
    if args.sunlight_burst_frames is not None and args.sunlight_burst_frames < 1:
        raise UsageError(
            f"--sunlight-burst-frames must be at least 1 frame, got {args.sunlight_burst_frames}"
        )
    if args.through_ros2 and args.block is None:
        raise UsageError("--through-ros2 needs --block ROWS")
    if args.through_ros2 and args.report is not None:
        raise UsageError("--report is for the in-process block run, not --through-ros2")
    if args.through_ros2 and args.vineyard == ALL_PRESETS:
        raise UsageError("--vineyard all is for in-process runs: give --through-ros2 one preset")
    settings = load_settings(args)
    if args.sunlight_burst_frames is not None and settings["sim"].sensor.sunlight_share <= 0:
        raise UsageError(
            "--sunlight-burst-frames needs sunlight: --sunlight SHARE above 0 "
            "(or sim.sensor.sunlight_share in the config)"
        )
    files = REPORT_FILES if args.block is None else BLOCK_REPORT_FILES
    report = [] if args.report is None else [args.report / n for n in files]
    # Claimed before the episodes run: an existing output needs --overwrite.
    claim_outputs([args.json, *report], overwrite=args.overwrite, inputs=[args.config])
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

    command = "vinenav sim " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["sim"] else "vinenav sim"
    if args.block is not None:
        return _run_block(args, vin, sim, planner, effective, warning, command)

    from vinenav.sim.evaluate import format_summary, simulate

    result = simulate(
        planner,
        sim,
        args.episodes,
        args.seed,
        mode=mode,
        mode_effective=effective,
        classifier={
            "model": vin.planner.model,
            "loaded": planner.classifier is not None,
            "warning": warning,
        },
        command=command,
        planner_camera=vin.camera,
        camera_warning=camera_warning,
        json_path=args.json,
        report_dir=args.report,
        progress=not args.quiet,
        vineyards=tuple(PRESETS) if args.vineyard == ALL_PRESETS else (),
    )
    print(format_summary(result.figures))
    if args.json:
        print(f"figures: {args.json}")
    if args.report:
        print(f"report: {args.report}/ (" + ", ".join(REPORT_FILES) + ")")
    return 0


def _run_block(
    args: argparse.Namespace,
    vin: Any,
    sim: Any,
    planner: Any,
    effective: str,
    warning: str | None,
    command: str,
) -> int:
    """``vinenav sim --block``: the world's block is the planner's ``block:`` section."""
    from dataclasses import replace

    from vinenav.core.block import BlockFollower
    from vinenav.sim.block import format_block_summary, simulate_block
    from vinenav.sim.vineyard import PRESETS

    b = vin.block
    # the world's other block keys (sim.block.end) stay the sim: section's
    block = replace(sim.block, rows=b.rows, skip=b.skip, first=b.first, headland_m=b.headland_m)
    sim = replace(sim, block=block)
    if args.through_ros2:
        return _run_block_ros2(args, vin, sim, command)
    result = simulate_block(
        BlockFollower(planner),
        sim,
        args.episodes,
        args.seed,
        command=command,
        classifier={
            "model": vin.planner.model,
            "loaded": planner.classifier is not None,
            "mode_effective": effective,
            "warning": warning,
        },
        json_path=args.json,
        report_dir=args.report,
        progress=not args.quiet,
        vineyards=tuple(PRESETS) if args.vineyard == ALL_PRESETS else (),
    )
    print(format_block_summary(result.figures))
    if args.json:
        print(f"figures: {args.json}")
    if args.report:
        print(f"report: {args.report}/ (block.png, overlay.gif, summary.json)")
    return 0


def _run_block_ros2(args: argparse.Namespace, vin: Any, sim: Any, command: str) -> int:
    """``vinenav sim --block ROWS --through-ros2``: the node process's parameter file and
    log go to a new temporary folder (kept, and printed)."""
    import importlib.util
    import tempfile

    if importlib.util.find_spec("rclpy") is None:
        raise UsageError("--through-ros2 needs rclpy (ROS 2): install the [ros] extra")
    from vinenav.sim.block import format_block_summary
    from vinenav.sim.ros_bridge import format_ros2_summary, simulate_block_ros2

    workdir = Path(tempfile.mkdtemp(prefix="vinenav-ros2-"))
    result = simulate_block_ros2(
        vin,
        sim,
        args.episodes,
        args.seed,
        workdir,
        command=command,
        json_path=args.json,
        progress=not args.quiet,
    )
    print(format_block_summary(result.figures))
    print(format_ros2_summary(result.figures))
    print(f"node log: {result.figures['ros2']['node_log']}")
    if args.json:
        print(f"figures: {args.json}")
    return 0
