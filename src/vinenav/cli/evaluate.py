"""``vinenav evaluate``: Table 2 (precision, recall, f1; averages), confusion matrix."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vinenav.cli.options import add_overwrite_option, data_files, model_files
from vinenav.errors import UsageError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "evaluate",
        help="evaluate a model: Table 2, confusion matrix, cross-domain",
        description=(
            "MODEL is 'default' (the bundled model, as for sim and run), a training run folder / "
            ".safetensors (torch) or an .onnx file with its "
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
    add_overwrite_option(p)
    p.add_argument(
        "--mirror-average",
        action="store_true",
        default=None,
        help="torch checkpoints: average each frame with its mirror image, left/right swapped",
    )
    p.set_defaults(func=run)


#: What ``--out DIR`` gets.
REPORT_FILES = ("report.json", "report.md", "confusion.png")


def run(args: argparse.Namespace) -> int:
    from vinenav.io.outputs import claim_outputs, write_text
    from vinenav.training.evaluate import evaluate, markdown

    folder = None if args.out is None else Path(args.out)
    in_folder = [] if folder is None else [folder / n for n in REPORT_FILES]
    # --json may name the folder's own report.json (the same text): then it is written once.
    json_path = None if args.json is None else Path(args.json)
    if json_path is not None and any(json_path.resolve() == p.resolve() for p in in_folder):
        json_path = None
    from vinenav.cnn.runtime import resolve_model

    # 'default' is the bundled file, not a name in the working folder.
    claim_outputs(
        [json_path, *in_folder],
        overwrite=args.overwrite,
        inputs=[*model_files(resolve_model(args.model)), *data_files(args.data)],
    )
    try:
        result = evaluate(
            args.model, args.data, args.split, args.out, args.threads, args.mirror_average
        )
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    print(markdown(result))
    if json_path is not None:
        write_text(json_path, json.dumps(result, indent=2), overwrite=args.overwrite)
    return 0
