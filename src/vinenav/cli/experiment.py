"""``vinenav experiment field``: the field-learning summary (scripts/field_learning.sh);
``vinenav experiment freeze``: what to unfreeze, chosen on held-out visual families."""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterable
from pathlib import Path

from vinenav.cli.main import COMMANDS
from vinenav.cli.options import add_overwrite_option


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser("experiment", help=COMMANDS["experiment"][1])
    sub = p.add_subparsers(dest="experiment", metavar="EXPERIMENT", required=True)
    f = sub.add_parser(
        "field",
        help="learning from the field: accuracy before/after fine-tuning on the robot's labels",
        description="RUN_DIR AUTO_DIR: read the 'vinenav evaluate --json' reports in RUN_DIR "
        "(before.json, after.json; old_before.json, old_after.json and oracle_after.json if "
        "there) and AUTO_DIR/autolabel.json, write RUN_DIR/field_learning.json and .png. "
        "--oracle AUTO_DIR OUT_DIR: copy the auto-labelled frames to OUT_DIR relabelled with "
        "the simulator's truth (the control run).",
    )
    f.add_argument("first", type=Path, metavar="RUN_DIR|AUTO_DIR")
    f.add_argument("second", type=Path, metavar="AUTO_DIR|OUT_DIR")
    f.add_argument(
        "--oracle",
        action="store_true",
        help="copy AUTO_DIR to OUT_DIR with the true labels instead of summarising",
    )
    f.add_argument("--json", type=Path, help="also write the summary here")
    add_overwrite_option(f)
    f.set_defaults(func=run_field)
    z = sub.add_parser(
        "freeze",
        help="what to unfreeze: one run per freeze depth, judged on held-out visual families",
        description="RUN_DIR: read RUN_DIR/freeze_N/metrics.json (vinenav train --freeze-blocks "
        "N --out RUN_DIR/freeze_N) and the 'vinenav evaluate --json' reports "
        "RUN_DIR/freeze_N/heldout_FAMILY.json of every depth N, write RUN_DIR/freeze.json: per "
        "depth the validation accuracy (training domain) and each held-out family's accuracy "
        "and recalls; the choice is the best mean held-out accuracy (ties: the more frozen).",
    )
    z.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    z.add_argument("--json", type=Path, help="also write the summary here")
    add_overwrite_option(z)
    z.set_defaults(func=run_freeze)


def run_field(args: argparse.Namespace) -> int:
    from vinenav.experiments.field_report import REPORTS, oracle_copy, summarise

    if args.oracle:
        print(json.dumps(oracle_copy(args.first, args.second, overwrite=args.overwrite)))
        return 0
    # The reports read: --json may be none of them (nor inside AUTO_DIR).
    _claim_json(args, [*(args.first / f"{name}.json" for name in REPORTS), args.second])
    out = summarise(args.first, args.second, overwrite=args.overwrite)
    print(json.dumps({k: v for k, v in out.items() if not k.startswith("confusion")}, indent=2))
    _write_json(args, out)
    return 0


def run_freeze(args: argparse.Namespace) -> int:
    from vinenav.experiments.freeze_report import run_folders, summarise

    _claim_json(args, run_folders(args.run_dir).values())
    out = summarise(args.run_dir, overwrite=args.overwrite)
    for depth, row in out["depths"].items():
        fams = ", ".join(f"{k} {v['accuracy']:.3f}" for k, v in row["held_out"].items())
        print(f"freeze {depth:>2}: val {row['val_accuracy']:.3f} | held out: {fams}")
    choice, by_val = out["choice"], out["choice_by_val"]
    print(f"choice (held out): freeze {choice}; by validation: freeze {by_val}")
    _write_json(args, out)
    return 0


def _claim_json(args: argparse.Namespace, inputs: Iterable[Path]) -> None:
    """--json is refused before any work when it exists (kept unless --overwrite) or is one
    of the command's ``inputs`` (or inside an input folder), whatever --overwrite says."""
    from vinenav.io.outputs import claim_outputs

    claim_outputs([args.json], overwrite=args.overwrite, inputs=inputs)


def _write_json(args: argparse.Namespace, out: dict[str, object]) -> None:
    from vinenav.io.outputs import write_text

    if args.json is not None:
        text = json.dumps(out, indent=2) + "\n"
        write_text(args.json, text, overwrite=args.overwrite)
