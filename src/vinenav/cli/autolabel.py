"""``vinenav autolabel --vineyard PRESET --frames N --out DIR``: the robot labels its own frames.

Drives the simulator with the depth layer (and deliberate heading perturbations, so side
views occur), labels each confident, stable, sharp frame from d, and records the simulator's
ground truth for it (manifest column ``correct``). The data set gets train/val splits, ready
for ``vinenav train --finetune``; ``DIR/autolabel.json`` has the counts and the share of
wrong labels.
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
    p.add_argument("--vineyard", required=True, help="vineyard preset to drive in")
    p.add_argument("--frames", type=int, required=True, help="number of frames to label")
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


def run(args: argparse.Namespace) -> int:
    from vinenav.experiments.field_learning import collect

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
