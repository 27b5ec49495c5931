"""``vinenav explain``: Grad-CAM and feature maps of a trained model, as PNGs."""

from __future__ import annotations

import argparse
from pathlib import Path

from vinenav.cli.options import add_overwrite_option, data_files, model_files
from vinenav.errors import UsageError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("explain", help="Grad-CAM and feature maps of a model")
    p.add_argument("model", help="training run folder or .safetensors checkpoint")
    p.add_argument("images", nargs="*", help="image files")
    p.add_argument("--data", help="take images from this data set instead")
    p.add_argument("--per-class", type=int, default=1, help="with --data: images per class")
    p.add_argument("--split", default="test", help="with --data: split to draw from")
    p.add_argument("--out", default="runs/explain")
    p.add_argument("--channels", type=int, default=8, help="feature maps shown per depth")
    add_overwrite_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from vinenav.io.outputs import claim_outputs
    from vinenav.training.data import load_split
    from vinenav.training.explain import explain_image, output_paths
    from vinenav.training.models import load_checkpoint

    images = [Path(p) for p in args.images]
    if args.data:
        samples = load_split(args.data, args.split)
        for label in ("left", "center", "right"):
            chosen = [s for s in samples if s.label == label][: args.per_class]
            images += [Path(args.data) / s.path for s in chosen]
    if not images:
        raise UsageError("no images: name image files or --data DIR")
    if args.channels < 1:
        raise UsageError(f"--channels must be at least 1, got {args.channels}")
    # Each image's two PNGs, claimed before the model loads: kept unless --overwrite, never
    # an input, and two images of the same folder and stem may not share them.
    outputs = [p for image in images for p in output_paths(image, args.out)]
    claim_outputs(
        outputs,
        overwrite=args.overwrite,
        inputs=[*model_files(args.model), *data_files(args.data), *images],
    )
    ck = load_checkpoint(args.model)
    for image in images:
        for path in explain_image(ck, image, args.out, args.channels):
            print(f"[explain] wrote {path}")
    return 0
