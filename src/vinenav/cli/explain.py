"""``vinenav explain``: what a model looks at, as PNGs over the user's own photos.

The shipped model and any ``.onnx``: occlusion sensitivity and feature maps through ONNX
Runtime (:mod:`vinenav.viz.explain`). A torch checkpoint (training run folder or
``.safetensors``): Grad-CAM and feature maps (:mod:`vinenav.training.explain`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from vinenav.cli.options import add_overwrite_option, data_files, model_files
from vinenav.errors import UsageError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "explain",
        help="what a model looks at: occlusion/feature maps (ONNX), Grad-CAM (torch)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "model",
        help="'default' (the bundled model), an .onnx file, a training run folder or .safetensors",
    )
    p.add_argument("images", nargs="*", help="image files")
    p.add_argument("--data", help="take images from this data set instead")
    p.add_argument("--per-class", type=int, default=1, help="with --data: images per class")
    p.add_argument("--split", default="test", help="with --data: split to draw from")
    p.add_argument("--out", default="runs/explain")
    p.add_argument("--channels", type=int, default=8, help="feature maps shown per depth")
    add_overwrite_option(p)
    p.set_defaults(func=run)


def _stem(image: Path) -> str:
    return f"{image.parent.name}_{image.stem}"


def run(args: argparse.Namespace) -> int:
    from vinenav.cnn.runtime import resolve_model
    from vinenav.io.outputs import claim_outputs
    from vinenav.training.data import load_split, read_rgb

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
    model = resolve_model(args.model)
    if model is None:
        raise UsageError(f"model {args.model!r}: nothing to explain (name 'default' or a path)")
    out = Path(args.out)
    onnx = model.suffix.lower() == ".onnx"
    kinds = ("occlusion", "features") if onnx else ("gradcam", "features")
    outputs = [out / f"{_stem(i)}_{k}.png" for i in images for k in kinds]
    claim_outputs(
        outputs,
        overwrite=args.overwrite,
        inputs=[*model_files(model), *data_files(args.data), *images],
    )
    out.mkdir(parents=True, exist_ok=True)
    if onnx:
        from vinenav.cnn.runtime import OnnxClassifier
        from vinenav.viz.explain import explain_onnx

        clf = OnnxClassifier(model)
        for image in images:
            for path in explain_onnx(clf, read_rgb(image), _stem(image), out, args.channels):
                print(f"[explain] wrote {path}")
        return 0
    from vinenav.training.explain import explain_image
    from vinenav.training.models import load_checkpoint

    ck = load_checkpoint(model)
    for image in images:
        for path in explain_image(ck, image, out, args.channels):
            print(f"[explain] wrote {path}")
    return 0
