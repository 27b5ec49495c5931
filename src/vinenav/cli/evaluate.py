"""``vinenav evaluate``: Table 2 (precision, recall, f1; averages), confusion matrix."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vinenav.errors import UsageError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "evaluate",
        help="evaluate a model: Table 2, confusion matrix, cross-domain",
        description=(
            "MODEL is a training run folder / .safetensors (torch) or an .onnx file with its "
            "JSON sidecar. For the cross-domain test, split the data set with "
            "'vinenav dataset split DIR --by-domain D --share 0.18', train, then evaluate "
            "on --split test (the other domains)."
        ),
    )
    p.add_argument("model")
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test", choices=("train", "val", "test"))
    p.add_argument("--json", help="write the report as JSON here")
    p.add_argument("--out", help="folder for report.json, report.md and confusion.png")
    p.add_argument("--threads", type=int, default=0, help="CPU threads (0: default)")
    p.add_argument(
        "--mirror-average",
        action="store_true",
        default=None,
        help="torch checkpoints: average each frame with its mirror image, left/right swapped",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from vinenav.training.evaluate import evaluate, markdown

    try:
        result = evaluate(
            args.model, args.data, args.split, args.out, args.threads, args.mirror_average
        )
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    print(markdown(result))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=2), encoding="utf-8")
    return 0
