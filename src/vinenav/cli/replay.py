"""``vinenav replay BAG``: the planner over a recorded bag or RealSense recording.

Writes, under ``--out``: the commands as a bag of the input's family (``commands.bag`` for
ROS 1, a rosbag2 directory ``commands/`` otherwise), ``commands.csv``, ``overlay.mp4`` and
``summary.json``. None of them may exist unless ``--overwrite`` is given, and none may be
the input (or inside it). A message that cannot be read is a stop, counted in the summary;
the summary is always written.

Frames pair and the watchdog stops as on the node, by the ``ros:`` section of ``--config``
(``ros.pair_slop_s``, which ``--tolerance-ms`` overrides; ``ros.watchdog_timeout_s`` and
``ros.watchdog_period_s`` on the recording's receive clock).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tqdm import tqdm

from vinenav.cli.options import (
    add_config_options,
    add_overwrite_option,
    add_runtime_options,
    load_sections,
    runtime_flags,
)
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import Command
from vinenav.errors import UsageError
from vinenav.io.outputs import atomic_output, claim_outputs, write_text
from vinenav.io.sources import Frame

if TYPE_CHECKING:
    from vinenav.ros.config import RosConfig


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "replay",
        help="run the planner over a recorded bag or RealSense recording",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "bag", type=Path, help="ROS 1 .bag, rosbag2 directory, .db3/.mcap, or RealSense .db3/.bag"
    )
    p.add_argument(
        "--out", type=Path, default=None, help="output folder (default runs/replay/<bag name>)"
    )
    p.add_argument(
        "--depth-topic", default=None, help="depth topic (default: found by type and encoding)"
    )
    p.add_argument(
        "--color-topic", default=None, help="colour topic (default: found by type and encoding)"
    )
    add_config_options(p, "the planner sections and 'ros:' (pairing, watchdog)")
    p.add_argument(
        "--model",
        default=None,
        help="CNN model: 'default', a .onnx path or 'none' (default: config)",
    )
    add_runtime_options(p)
    p.add_argument(
        "--tolerance-ms",
        type=float,
        help="max depth/colour stamp difference (default: the config's ros.pair_slop_s, 20 ms)",
    )
    p.add_argument("--no-video", action="store_true", help="skip the overlay video")
    p.add_argument("--fps", type=float, default=15.0, help="overlay video frame rate")
    add_overwrite_option(p)
    p.set_defaults(func=run)


def load_settings(args: argparse.Namespace) -> tuple[VinenavConfig, RosConfig]:
    """The planner's and the node's (pairing, watchdog) configuration: ``--config``, then
    ``--model`` and ``--tolerance-ms`` (``ros.pair_slop_s``), then ``--set``."""
    flags: list[tuple[str, Any]] = [] if args.model is None else [("planner.model", args.model)]
    if args.tolerance_ms is not None:
        check_numbers(args)  # named as the option before the key's own bounds
        flags.append(("ros.pair_slop_s", args.tolerance_ms / 1000.0))
    loaded = load_sections(args, ["planner", "ros"], flags + runtime_flags(args))
    return loaded["planner"], loaded["ros"]


def check_numbers(args: argparse.Namespace) -> None:
    """The numeric options, refused before any work (NaN fails every comparison)."""
    if args.tolerance_ms is not None and not (0 <= args.tolerance_ms < math.inf):
        raise UsageError(f"--tolerance-ms {args.tolerance_ms} must be >= 0 and finite")
    if not args.no_video and not (0 < args.fps < math.inf):
        raise UsageError(f"--fps {args.fps} must be > 0 and finite (or pass --no-video)")


def run(args: argparse.Namespace) -> int:
    from vinenav.io.bags import (
        BagError,
        BagFrames,
        bag_family,
        commands_bag_path,
        write_commands_bag,
    )
    from vinenav.io.commands import CommandLog
    from vinenav.io.drive import drive
    from vinenav.io.video import OverlayVideo

    bag = Path(args.bag)
    cfg, ros = load_settings(args)  # a bad config is named before the bag is opened
    check_numbers(args)
    try:
        family = bag_family(bag)
    except BagError as exc:
        raise UsageError(str(exc)) from exc
    out = Path(args.out) if args.out is not None else Path("runs/replay") / bag.stem
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: is a file, not a folder")
    bag_out, csv_out, summary_out = (
        commands_bag_path(out, family),
        out / "commands.csv",
        out / "summary.json",
    )
    video_out = None if args.no_video else out / "overlay.mp4"
    inputs = [bag, args.config]
    # All outputs are claimed before any work: an existing one needs --overwrite, and none
    # may be (or hold, or lie inside) the input.
    claim_outputs(
        [bag_out, csv_out, video_out, summary_out], overwrite=args.overwrite, inputs=inputs
    )
    try:
        # The node's pairing and watchdog (ros: section), so the replay stops where it did.
        frames = BagFrames(
            bag,
            args.depth_topic,
            args.color_topic,
            ros.pair_slop_s,
            watchdog=(ros.watchdog_timeout_s, ros.watchdog_period_s),
        )
    except BagError as exc:
        raise UsageError(str(exc)) from exc
    from vinenav.factory import create_planner

    planner = create_planner(cfg)  # a missing or broken model: every command a stop, logged
    info = frames.info
    print(
        f"{bag}: {info.family} bag, depth {info.depth_topic}, colour {info.color_topic}"
        + (" (RealSense recording)" if info.realsense else "")
    )

    records: list[tuple[float, Command]] = []
    ow = bool(args.overwrite)
    with contextlib.ExitStack() as outputs:
        # Written under temporary names, renamed into place when the stack closes.
        csv_path = outputs.enter_context(atomic_output(csv_out, overwrite=ow, inputs=inputs))
        video = None
        if video_out is not None:
            video_path = outputs.enter_context(
                atomic_output(video_out, overwrite=ow, inputs=inputs)
            )
            video = OverlayVideo(video_path, fps=args.fps)
        bar = tqdm(desc="replay", unit="frame", leave=False)
        with CommandLog(csv_path) as log:

            def on_command(frame: Frame, cmd: Command) -> None:
                log.write(frame.stamp_s, cmd)
                records.append((frame.stamp_s, cmd))
                if video is not None:
                    video.add(frame.rgb, frame.depth, cmd)
                bar.update()

            start = time.perf_counter()
            try:
                stats = drive(frames, planner, on_command)
            except BagError as exc:
                raise UsageError(str(exc)) from exc
            finally:
                bar.close()
                if video is not None:
                    video.close()
        wall = time.perf_counter() - start
    write_commands_bag(bag_out, info.family, records, overwrite=ow, inputs=inputs)
    for reason, count in frames.skipped.items():
        print(f"WARNING: {count} x {reason} (skipped, a stop each)", file=sys.stderr)
    if frames.note:
        print(f"WARNING: {frames.note}", file=sys.stderr)
    summary = {
        "bag": str(bag),
        "family": info.family.value,
        "realsense": info.realsense,
        "depth_topic": info.depth_topic,
        "color_topic": info.color_topic,
        "pairing": vars(frames.pairer.stats),
        **stats.as_dict(),
        "skipped_messages": dict(frames.skipped),
        "complete": not frames.note,
        "note": frames.note or None,
        "wall_s": wall,
        "frames_per_s": stats.frames / wall if wall > 0 else None,
        "outputs": {
            "bag": str(bag_out),
            "csv": str(csv_out),
            "video": None if video is None or not video.frames else str(video_out),
        },
    }
    write_text(summary_out, json.dumps(summary, indent=2) + "\n", overwrite=ow, inputs=inputs)
    print(f"{stats.frames} commands ({stats.stops} stops) -> {bag_out}, {csv_out}")
    if stats.frames == 0:
        raise UsageError(f"{bag}: no depth/colour pairs within {1000 * ros.pair_slop_s:g} ms")
    return 0
