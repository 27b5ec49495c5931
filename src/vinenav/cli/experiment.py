"""``vinenav experiment field``: the field-learning summary (scripts/field_learning.sh)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vinenav.cli.main import COMMANDS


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
    f.set_defaults(func=run_field)


def run_field(args: argparse.Namespace) -> int:
    from vinenav.experiments.field_report import oracle_copy, summarise

    if args.oracle:
        print(json.dumps(oracle_copy(args.first, args.second)))
        return 0
    out = summarise(args.first, args.second)
    print(json.dumps({k: v for k, v in out.items() if not k.startswith("confusion")}, indent=2))
    return 0
