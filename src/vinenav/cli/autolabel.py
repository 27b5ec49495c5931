"""``vinenav autolabel``: the robot labels its own frames from its depth layer.

``vinenav autolabel --recording FILE --out DIR``: a real recording (rosbag2 folder or .db3 /
.mcap, ROS 1 .bag, RealSense .bag) replayed through the depth-only planner; each frame the
depth layer is sure of is written with its class and heading from d (manifest ``d_px`` and
``yaw_deg``), the others are skipped (reasons in ``DIR/autolabel.json``).

``vinenav autolabel --vineyard PRESET --frames N --out DIR``: drives the simulator with the
depth layer (and deliberate heading perturbations, so side views occur), labels each
confident, stable, sharp frame from d, and records the simulator's ground truth for it
(manifest column ``correct``). The data set gets train/val splits, ready for
``vinenav train --finetune``; ``DIR/autolabel.json`` has the counts and the share of wrong
labels.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vinenav.cli.options import add_config_options, add_overwrite_option, load_sections
from vinenav.config import Loaded
from vinenav.errors import UsageError


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "autolabel",
        help="label simulator frames from the depth layer (learning from the field)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--recording", type=Path, help="label this recording's frames")
    what.add_argument("--vineyard", help="simulator: vineyard preset to drive in")
    p.add_argument(
        "--frames",
        type=int,
        help="simulator: number of frames to label (required); recording: read at most this many",
    )
    p.add_argument("--domain", default="", help="recording: vineyard type (default: file stem)")
    p.add_argument("--out", type=Path, required=True, help="data-set folder (created or added to)")
    p.add_argument("--seed", type=int, default=0, help="simulator and perturbation seed")
    p.add_argument(
        "--image-scale", type=float, default=0.5, help="render at this fraction of 640x480"
    )
    p.add_argument(
        "--max-steps", type=int, default=None, help="give up after this many steps (default 40 x N)"
    )
    add_config_options(p, "the planner sections, 'autolabel:' and 'perturb:'")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_overwrite_option(p)
    p.set_defaults(func=run)


def load_settings(args: argparse.Namespace) -> Loaded:
    """The planner's, the labeller's and the perturbations' sections."""
    return load_sections(args, ["planner", "autolabel", "perturb"])


def run_recording(args: argparse.Namespace) -> int:
    from vinenav.datasets.from_recording import label_recording
    from vinenav.io.outputs import claim_output, write_text

    if args.frames is not None and args.frames <= 0:
        raise UsageError(f"--frames {args.frames} must be positive")
    summary_path = Path(args.out) / "autolabel.json"
    claim_output(summary_path, overwrite=args.overwrite, inputs=[args.recording])
    # The data set may not be written into the recording (a rosbag2 folder) either.
    claim_output(Path(args.out) / "manifest.csv", overwrite=True, inputs=[args.recording])
    settings = load_settings(args)
    report = label_recording(
        args.recording,
        args.out,
        planner_config=settings["planner"],
        label_config=settings["autolabel"],
        domain=args.domain,
        max_frames=args.frames,
        seed=args.seed,
    )
    summary = report.as_dict()
    write_text(summary_path, json.dumps(summary, indent=2) + "\n", overwrite=args.overwrite)
    print(
        f"{report.labelled} of {report.frames} frames labelled from {args.recording}: "
        + ", ".join(f"{k} {v}" for k, v in summary["labels"].items())
        + f" -> {args.out}"
    )
    if not report.labelled:
        raise UsageError(
            f"{args.recording}: no frame labelled (the depth layer was never sure: "
            + ", ".join(f"{k} {v}" for k, v in summary["reasons"].items())
            + ")"
        )
    return 0


def run(args: argparse.Namespace) -> int:
    from vinenav.experiments.field_learning import collect

    if args.recording is not None:
        return run_recording(args)
    if args.frames is None:
        raise UsageError("--vineyard needs --frames N")
    if args.frames <= 0:
        raise UsageError(f"--frames {args.frames} must be positive")
    from vinenav.io.outputs import claim_outputs, write_text

    settings = load_settings(args)
    # The report is claimed before the simulator starts (kept unless --overwrite); the data
    # set is added to, and its frames never overwrite a file (AutoLabelWriter).
    report_path = Path(args.out) / "autolabel.json"
    claim_outputs([report_path], overwrite=args.overwrite, inputs=[args.config])
    report = collect(
        args.out,
        args.vineyard,
        args.frames,
        seed=args.seed,
        image_scale=args.image_scale,
        planner_config=settings["planner"],
        label_config=settings["autolabel"],
        perturb=settings["perturb"],
        max_steps=args.max_steps,
        progress=not args.no_progress,
    )
    summary = report.as_dict()
    write_text(report_path, json.dumps(summary, indent=2) + "\n", overwrite=args.overwrite)
    share = summary["wrong_share"]
    print(
        f"{report.labelled} frames labelled in {report.steps} steps ({report.episodes} episodes): "
        + ", ".join(f"{k} {v}" for k, v in summary["labels"].items())
        + (f"; wrong {100 * share:.1f} %" if share is not None else "")
        + f" -> {args.out}"
    )
    if report.labelled < args.frames:
        raise UsageError(
            f"only {report.labelled} of {args.frames} frames labelled within {report.steps} steps "
            "(raise --max-steps)"
        )
    return 0
