"""``vinenav run --source realsense | bag FILE | sim``: the planner live, without middleware.

Commands go to stdout as CSV (stamp, linear, angular, source, reason, d_px), or to
``--csv``. ``realsense`` opens a connected camera (depth aligned to colour, 640x480 at
30 fps); ``bag FILE`` plays a RealSense recording through the SDK (any other bag through
rosbags); ``sim`` drives the MuJoCo vineyard simulator in closed loop.
"""

from __future__ import annotations

import argparse
import contextlib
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
from vinenav.core.types import Command
from vinenav.errors import UsageError
from vinenav.io.outputs import atomic_output, claim_outputs
from vinenav.io.sources import Frame

logger = logging.getLogger(__name__)


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "run",
        help="run the planner live on a RealSense, a recording or the simulator",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--source",
        nargs="+",
        required=True,
        metavar="KIND",
        help="realsense | bag FILE | sim",
    )
    p.add_argument(
        "--frames", type=int, default=None, help="stop after N frames (default: no limit)"
    )
    p.add_argument(
        "--csv", type=Path, default=None, help="write the commands here instead of stdout"
    )
    add_config_options(p, "the planner sections, and 'sim:' with --source sim")
    p.add_argument("--model", default=None, help="CNN model: 'default', a .onnx path or 'none'")
    add_runtime_options(p)
    p.add_argument("--width", type=int, default=640, help="RealSense stream width")
    p.add_argument("--height", type=int, default=480, help="RealSense stream height")
    p.add_argument("--fps", type=int, default=30, help="RealSense stream rate")
    p.add_argument(
        "--vineyard", default=None, help="sim: vineyard preset (default: the sim config's)"
    )
    p.add_argument(
        "--image-scale", type=float, default=None, help="sim: render at this fraction of 640x480"
    )
    p.add_argument("--seed", type=int, default=0, help="sim: episode seed")
    p.add_argument(
        "--record",
        type=Path,
        default=None,
        help="also record the frames as a bag: NAME.bag (ROS 1), NAME.mcap or NAME.db3 (that "
        "one rosbag2 storage file), any other NAME a rosbag2 sqlite3 folder",
    )
    add_overwrite_option(p)
    p.set_defaults(func=run)


def load_settings(args: argparse.Namespace) -> Loaded:
    """The planner's configuration (``--model`` on top) and, for ``--source sim``, the
    simulator's (``--vineyard``, ``--image-scale`` on top), then ``--set``."""
    flags: list[tuple[str, Any]] = [] if args.model is None else [("planner.model", args.model)]
    sections = ["planner"]
    if args.source[0] == "sim":
        sections.append("sim")
        if args.vineyard is not None:
            flags.append(("sim.vineyard", args.vineyard))
        if args.image_scale is not None:
            flags.append(("sim.image_scale", args.image_scale))
    return load_sections(args, sections, flags + runtime_flags(args))


def run(args: argparse.Namespace) -> int:
    from vinenav.io.commands import CommandLog
    from vinenav.io.drive import drive
    from vinenav.io.opening import open_source

    if args.frames is not None and args.frames <= 0:
        raise UsageError(f"--frames {args.frames} must be positive")
    settings = load_settings(args)
    sim = None
    if args.source[0] == "sim":
        from vinenav.sim.config import simulated_camera

        sim, warning = simulated_camera(
            settings["sim"], settings["planner"].camera, settings.gives("sim.camera")
        )
        if warning:
            logger.warning("%s", warning)
    bag_input = Path(args.source[1]) if args.source[0] == "bag" and len(args.source) > 1 else None
    inputs = [bag_input, args.config]
    # Outputs are claimed before the source opens: an existing one needs --overwrite, and
    # none may be (or hold, or lie inside) the recording being played.
    claim_outputs([args.csv, args.record], overwrite=args.overwrite, inputs=inputs)
    family = None
    if args.record is not None:
        from vinenav.io.bags import BagError, family_for_output

        try:
            family = family_for_output(args.record)
        except BagError as exc:
            raise UsageError(f"--record {exc}") from exc
    source = open_source(
        args.source, width=args.width, height=args.height, fps=args.fps, sim=sim, seed=args.seed
    )
    from vinenav.factory import create_planner

    planner = create_planner(settings["planner"])  # a missing model: every command a stop
    with contextlib.ExitStack() as outputs:
        recorder = None
        if args.record is not None and family is not None:
            from vinenav.core.camera import frame_intrinsics
            from vinenav.io.bags import FrameRecorder

            # CameraInfo beside both images: the frame's own intrinsics where the source gives
            # them (RealSense, a bag's camera_info), else the camera the frames come from.
            camera = sim.camera if sim is not None else settings["planner"].camera
            recorder = FrameRecorder(
                args.record,
                family,
                overwrite=args.overwrite,
                inputs=inputs,
                depth_info=frame_intrinsics(camera),
                color_info=camera.color,
            )
            # Closed also when the run is interrupted: the bag then holds the frames so far.
            outputs.callback(recorder.close)
        if args.csv is not None:
            csv_path = outputs.enter_context(
                atomic_output(args.csv, overwrite=args.overwrite, inputs=inputs)
            )
            log = CommandLog(csv_path)
        else:
            log = CommandLog(sys.stdout)

        def on_command(frame: Frame, cmd: Command) -> None:
            log.write(frame.stamp_s, cmd)
            if recorder is not None and frame.ok:
                recorder.write(frame.stamp_s, frame.depth, frame.rgb, frame.intrinsics)  # type: ignore[arg-type]

        interrupted = False
        try:
            stats = drive(source, planner, on_command, max_frames=args.frames)
        except KeyboardInterrupt:
            # Ctrl-C is how a live run ends: the CSV and the recording are kept, complete.
            interrupted = True
        finally:
            log.close()
            source.close()
    if interrupted:
        raise KeyboardInterrupt
    outcome = getattr(source, "outcome", "")
    print(
        f"{stats.frames} frames, {stats.stops} stops"
        + (f", episode ended: {outcome}" if outcome else ""),
        file=sys.stderr,
    )
    if stats.frames == 0:
        raise UsageError("the source gave no frames")
    return 0
