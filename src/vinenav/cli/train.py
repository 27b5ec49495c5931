"""``vinenav train``: train or fine-tune the CNN backup (DDP under torchrun)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from vinenav.cli.options import (
    add_config_options,
    add_overwrite_option,
    data_files,
    model_files,
    overrides_of,
)
from vinenav.errors import UsageError
from vinenav.training.models import ARCHS

if TYPE_CHECKING:
    from vinenav.training.train import TrainConfig


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "train",
        help="train or fine-tune the CNN backup",
        description=(
            "Transfer-learning training with the paper's recipe as defaults. Flags override "
            "--config. Scale out with: torchrun --nproc_per_node 2 -m vinenav train ..."
        ),
    )
    add_config_options(p, "'train:' (e.g. a run's config.yaml)")
    p.add_argument("--data", help="data-set folder with manifest.csv")
    p.add_argument("--out", help="output folder (default runs/train)")
    p.add_argument("--arch", choices=ARCHS)
    p.add_argument("--pretrained", help="'imagenet', 'none' or a weight file")
    p.add_argument("--epochs", type=int)
    p.add_argument("--batch-size", type=int)
    p.add_argument("--optimizer", choices=("rmsprop", "adamw", "sgd"))
    p.add_argument("--lr", type=float)
    p.add_argument("--weight-decay", type=float)
    p.add_argument("--dropout", type=float)
    p.add_argument("--zoom", type=float)
    p.add_argument("--brightness", type=float)
    p.add_argument(
        "--mirror", action="store_true", default=None, help="mirror with left/right swap"
    )
    p.add_argument("--colour", type=float, help="hue/saturation augmentation strength (0..1)")
    p.add_argument(
        "--mirror-average",
        action="store_true",
        default=None,
        help="the model averages each frame with its mirror image at inference",
    )
    p.add_argument(
        "--trivial-augment",
        action="store_true",
        default=None,
        help="TrivialAugmentWide's photometric operations (no shear, shift, rotation)",
    )
    p.add_argument("--erase", type=float, help="random-erasing probability (0..1)")
    p.add_argument("--input-size", type=int, nargs=2, metavar=("H", "W"))
    p.add_argument("--freeze-blocks", type=int, help="freeze stem + N stages (-1: whole trunk)")
    p.add_argument("--seed", type=int)
    p.add_argument("--workers", type=int)
    p.add_argument("--threads", type=int, help="torch threads per process")
    p.add_argument("--device", choices=("auto", "cpu", "cuda"))
    p.add_argument("--max-samples", type=int, help="cap the training split (quick runs)")
    p.add_argument(
        "--cache-copies",
        type=int,
        help="cache the frozen layers' outputs for N augmented copies (fast on CPUs)",
    )
    p.add_argument(
        "--channels-last",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="channels-last memory layout (default on)",
    )
    p.add_argument(
        "--heading",
        action="store_true",
        default=None,
        help="learn the yaw in bins (needs yaw_deg in the manifest): classes + row bearing",
    )
    p.add_argument(
        "--class-boundary-deg", type=float, help="heading models: |yaw| below this is centre"
    )
    p.add_argument(
        "--finetune",
        metavar="CHECKPOINT",
        help="continue from this model: a training run folder, .safetensors, or 'default' "
        "(the bundled model's float weights, where they ship beside it)",
    )
    p.add_argument("--replay", metavar="OLD_DIR", help="mix in this data set's training split")
    p.add_argument("--replay-share", type=float)
    add_overwrite_option(p)
    p.set_defaults(func=run)


FLAGS = [
    "data",
    "out",
    "arch",
    "pretrained",
    "epochs",
    "batch_size",
    "optimizer",
    "lr",
    "weight_decay",
    "dropout",
    "zoom",
    "brightness",
    "mirror",
    "colour",
    "mirror_average",
    "trivial_augment",
    "erase",
    "input_size",
    "freeze_blocks",
    "seed",
    "workers",
    "threads",
    "device",
    "max_samples",
    "channels_last",
    "cache_copies",
    "finetune",
    "replay",
    "replay_share",
    "heading",
    "class_boundary_deg",
]


def load_settings(args: argparse.Namespace) -> TrainConfig:
    """The ``train:`` section of ``--config``, the flags on top, then ``--set``."""
    from vinenav.training.train import load_train_config

    return load_train_config(args.config, {k: getattr(args, k) for k in FLAGS}, overrides_of(args))


#: What a run writes into its output folder (the output rule, vinenav.io.outputs).
RUN_FILES = ("model.safetensors", "config.yaml", "metrics.json", "history.png")


def claim_run(cfg: TrainConfig, overwrite: bool, config: Path | None = None) -> None:
    """Refuse (before any work) a run folder that holds an earlier run's files, unless
    ``overwrite``, and one that is, holds or lies inside an input of the run."""
    import os

    from vinenav.io.outputs import claim_outputs

    if os.environ.get("RANK", "0") != "0":
        return  # under torchrun the main process checks (it alone writes)
    weights = model_files(cfg.pretrained) + model_files(cfg.finetune)
    inputs = [config, *data_files(cfg.data), *data_files(cfg.replay), *weights]
    out = Path(cfg.out)
    claim_outputs([out / n for n in RUN_FILES], overwrite=overwrite, inputs=inputs)


def finetune_weights(spec: str) -> str:
    """The checkpoint ``--finetune`` names, through the one model resolver: ``default`` (or
    any ``NAME.onnx``) means the float weights ``NAME.safetensors`` beside it, since an ONNX
    graph (INT8 at that) cannot be trained on."""
    from vinenav.cnn.runtime import resolve_model

    path = resolve_model(spec)
    if path is None:
        raise UsageError(f"--finetune {spec!r}: nothing to continue from")
    if path.suffix.lower() != ".onnx":
        return str(path)
    weights = path.with_suffix(".safetensors")
    if not weights.is_file():
        raise UsageError(
            f"--finetune {spec}: {path.name} is an ONNX model and no float weights "
            f"({weights.name}) ship beside it; fine-tune from a training run folder or "
            ".safetensors checkpoint"
        )
    return str(weights)


def run(args: argparse.Namespace) -> int:
    from vinenav.training.train import train

    if args.finetune:
        args.finetune = finetune_weights(args.finetune)
    cfg = load_settings(args)
    claim_run(cfg, args.overwrite, args.config)
    train(cfg)
    return 0
