"""``vinenav compare``: the paper's Table 3 (parameters, GFLOPs, accuracy) as markdown."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from vinenav.cli.options import (
    add_config_options,
    add_overwrite_option,
    data_files,
    model_files,
    overrides_of,
)
from vinenav.errors import UsageError

if TYPE_CHECKING:
    from vinenav.training.train import TrainConfig


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from vinenav.training.models import ARCHS

    p = sub.add_parser(
        "compare",
        help="compare architectures: parameters, GFLOPs, accuracy",
        description=(
            "Counts parameters and GFLOPs of each network and (unless --no-train) trains "
            "each with the same settings on the same split and evaluates its test split."
        ),
    )
    p.add_argument("--archs", nargs="+", default=list(ARCHS), choices=ARCHS, metavar="ARCH")
    p.add_argument("--data", help="data set with a split (needed unless --no-train)")
    p.add_argument("--out", default="runs/compare")
    p.add_argument("--no-train", action="store_true", help="only parameters and GFLOPs")
    add_config_options(p, "'train:', shared by every network")
    p.add_argument("--epochs", type=int)
    p.add_argument("--batch-size", type=int)
    p.add_argument("--lr", type=float)
    p.add_argument("--input-size", type=int, nargs=2, metavar=("H", "W"))
    p.add_argument("--freeze-blocks", type=int)
    p.add_argument("--max-samples", type=int)
    p.add_argument("--threads", type=int)
    p.add_argument("--seed", type=int)
    p.add_argument(
        "--weights",
        nargs="+",
        default=[],
        metavar="ARCH=WEIGHTS",
        help="per-network --pretrained (a file, 'imagenet' for timm's hub, or 'none')",
    )
    add_overwrite_option(p)
    p.set_defaults(func=run)


def load_settings(args: argparse.Namespace) -> TrainConfig:
    """The ``train:`` section of ``--config``, the flags on top, then ``--set``."""
    from vinenav.training.train import load_train_config

    keys = ("data", "epochs", "batch_size", "lr", "input_size", "freeze_blocks")
    overrides = {k: getattr(args, k) for k in (*keys, "max_samples", "threads", "seed")}
    return load_train_config(args.config, overrides, overrides_of(args))


def run(args: argparse.Namespace) -> int:
    from vinenav.training.compare import compare, table_markdown

    weights = {}
    for item in args.weights:
        arch, sep, value = item.partition("=")
        if not sep or not value:
            raise UsageError(f"--weights takes ARCH=WEIGHTS, got {item!r}")
        weights[arch] = value
    base = load_settings(args)
    # Every file the comparison writes is claimed first (kept unless --overwrite): the tables
    # and, when it trains, each network's run and its evaluation.
    from pathlib import Path

    from vinenav.cli.evaluate import REPORT_FILES
    from vinenav.cli.train import RUN_FILES
    from vinenav.io.outputs import claim_outputs

    out = Path(args.out)
    files = [out / "compare.md", out / "compare.json"]
    if not args.no_train:
        for arch in args.archs:
            files += [out / arch / n for n in RUN_FILES]
            files += [out / arch / "eval" / n for n in REPORT_FILES]
    weight_files = [f for w in weights.values() for f in model_files(w)]
    claim_outputs(
        files, overwrite=args.overwrite, inputs=[args.config, *data_files(base.data), *weight_files]
    )
    rows = compare(args.archs, base, args.out, not args.no_train, weights)
    print(table_markdown(rows))
    print(f"[compare] wrote {args.out}/compare.md and compare.json")
    return 0
