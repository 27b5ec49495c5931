"""``vinenav export``: a trained checkpoint to ONNX (fp32, fp16, int8, pruned)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vinenav.cli.options import add_overwrite_option, data_files, model_files
from vinenav.errors import UsageError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "export",
        help="export a checkpoint to ONNX (fp32/fp16/int8, pruned)",
        description=(
            "Export a trained checkpoint (a training output folder or its model.safetensors) "
            "to ONNX with a torch vs ONNX Runtime parity check; optionally FP16, static INT8 "
            "(QDQ, per-channel, calibrated on training images) and structured channel pruning "
            "with a short fine-tune. Every model gets its JSON sidecar; DIR/export.json sums up."
        ),
    )
    p.add_argument(
        "checkpoint", metavar="CHECKPOINT", help="training output folder or .safetensors"
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--fp16", action="store_true", help="also write an FP16 model (fp32 I/O)")
    p.add_argument("--int8", action="store_true", help="also write a static INT8 model")
    p.add_argument("--calib", type=int, default=100, metavar="N", help="INT8 calibration images")
    p.add_argument("--calib-method", choices=("minmax", "percentile", "entropy"), default="minmax")
    p.add_argument(
        "--prune",
        type=float,
        nargs="+",
        default=[],
        metavar="RATIO",
        help="also prune this share of channels (0..1); several ratios give a trade-off curve",
    )
    p.add_argument(
        "--evaluate",
        choices=("val", "test"),
        help="also measure accuracy on this split and latency (1 thread); plots the trade-off",
    )
    p.add_argument(
        "--finetune-steps",
        type=int,
        default=100,
        help="fine-tune steps after pruning (batch 16; 0: batch-norm re-estimation only)",
    )
    p.add_argument(
        "--finetune-freeze",
        type=int,
        default=0,
        metavar="N",
        help="keep the stem and N trunk stages fixed while fine-tuning (faster on a CPU)",
    )
    p.add_argument(
        "--data", metavar="DIR", help="data set (default: the one the checkpoint was trained on)"
    )
    p.add_argument(
        "--check", type=int, default=64, metavar="N", help="validation images for parity"
    )
    p.add_argument("--name", default="model", help="file stem of the artefacts (default model)")
    p.add_argument("--opset", type=int, default=17, help="ONNX opset (default 17)")
    p.add_argument(
        "--mirror-average",
        action="store_true",
        default=None,
        help="models average each frame with its mirror image, left/right swapped (2x compute)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_overwrite_option(p)
    p.set_defaults(func=run)


def claim_exports(args: argparse.Namespace) -> None:
    """Every file the export will write, claimed before the checkpoint loads: kept unless
    --overwrite, never the checkpoint or the data set (the output rule, vinenav.io.outputs)."""
    from vinenav.cnn.sidecar import sidecar_path
    from vinenav.io.outputs import claim_outputs

    out = Path(args.out)
    stems = [args.name] + ([f"{args.name}_fp16"] if args.fp16 else [])
    stems += [f"{args.name}_int8"] if args.int8 else []
    for ratio in args.prune:
        tag = f"{args.name}_pruned{round(ratio * 100):02d}"
        stems += [tag] + ([f"{tag}_int8"] if args.int8 else [])
    models = [out / f"{s}.onnx" for s in stems]
    files = [p for m in models for p in (m, sidecar_path(m))] + [out / "export.json"]
    if args.evaluate:
        files.append(out / "tradeoff.png")
    claim_outputs(
        files,
        overwrite=args.overwrite,
        inputs=[*model_files(args.checkpoint), *data_files(args.data)],
    )


def run(args: argparse.Namespace) -> int:

    if args.calib < 1:
        raise UsageError(f"--calib must be at least 1, got {args.calib}")
    if args.check < 1:
        raise UsageError(f"--check must be at least 1, got {args.check}")
    for ratio in args.prune:
        if not 0.0 < ratio < 1.0:
            raise UsageError(f"--prune must be between 0 and 1 (exclusive), got {ratio}")
    if args.finetune_steps < 0:
        raise UsageError(f"--finetune-steps must be >= 0, got {args.finetune_steps}")
    from vinenav.training.export import export_checkpoint, format_summary

    claim_exports(args)

    summary = export_checkpoint(
        args.checkpoint,
        args.out,
        fp16=args.fp16,
        int8=args.int8,
        calib=args.calib,
        prune=args.prune,
        data=args.data,
        name=args.name,
        check=args.check,
        finetune_steps=args.finetune_steps,
        finetune_freeze=args.finetune_freeze,
        calib_method=args.calib_method,
        opset=args.opset,
        progress=not args.json,
        mirror_average=args.mirror_average,
    )
    if args.evaluate:
        from vinenav.bench.cnn import measure_variants

        data = args.data or summary["data"]
        if data is None:
            raise UsageError("--evaluate needs a data set: pass --data DIR")
        summary = measure_variants(summary, data, args.evaluate, out_dir=args.out)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(format_summary(summary))
        print(f"summary: {Path(args.out) / 'export.json'}")
    return 0
