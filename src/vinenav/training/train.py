"""Transfer-learning training of the CNN backup (the paper's recipe as defaults).

Paper: ImageNet weights, 6 epochs, batch 64, RMSprop, weight decay, dropout, zoom and
brightness augmentation, cross-entropy, accuracy; a 70/15/15 split. The same function
runs as one process or under torchrun (DDP); only rank 0 writes files.

Outputs in ``out``: ``model.safetensors``, ``config.yaml`` (the resolved TrainConfig as a
``train:`` section, which ``--config`` reads back), ``metrics.json`` and ``history.png``.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from torch import nn
from torch.utils.data import DataLoader, Dataset, Subset
from torch.utils.data.distributed import DistributedSampler

from vinenav.config import load, spec, to_mapping
from vinenav.core.types import LABELS
from vinenav.datasets.layout import data_hash
from vinenav.errors import ConfigError, DatasetError
from vinenav.io.outputs import write_text
from vinenav.training import distributed
from vinenav.training.data import (
    OOD_LABEL,
    Augment,
    ImageDataset,
    Item,
    OutlierLoss,
    class_counts,
    items_of,
    load_split,
    replay_mix,
)
from vinenav.training.heading import HeadingBins
from vinenav.training.models import (
    ARCHS,
    DEFAULT_ARCH,
    VineNet,
    build_model,
    freeze_blocks,
    frozen_stage_count,
    load_checkpoint,
    save_checkpoint,
    split_model,
)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainConfig:
    """Training settings; the defaults are the paper's recipe (224 px, all layers trained)."""

    data: str = spec("", "data-set folder (vinenav.datasets.layout layout)")
    out: str = spec("runs/train", "output folder")
    arch: str = spec(DEFAULT_ARCH, "timm architecture", choices=ARCHS)
    pretrained: str = spec("imagenet", "'imagenet', 'none' (from scratch) or a weight file")
    epochs: int = spec(6, "passes over the training split", ge=1)
    batch_size: int = spec(64, "mini-batch size (global: split over DDP processes)", ge=1)
    optimizer: str = spec("rmsprop", "optimiser", choices=("rmsprop", "adamw", "sgd"))
    lr: float = spec(1e-4, "learning rate", gt=0.0, le=1.0)
    head_lr_scale: float = spec(10.0, "the new head learns this many times faster", gt=0.0)
    weight_decay: float = spec(1e-5, "weight decay", ge=0.0)
    dropout: float = spec(0.2, "dropout before the last dense layer", ge=0.0, lt=1.0)
    zoom: float = spec(0.2, "zoom augmentation: scale in [1 - zoom, 1 + zoom]", ge=0.0, lt=1.0)
    brightness: float = spec(0.2, "brightness augmentation: gain in [1 - b, 1 + b]", ge=0.0, lt=1.0)
    mirror: bool = spec(False, "also mirror images, swapping left and right")
    mirror_average: bool = spec(
        False,
        "the saved model averages each frame's logits with its mirror image's (left/right "
        "swapped) at inference: exactly mirror-symmetric, twice the compute",
    )
    colour: float = spec(
        0.0,
        "colour augmentation: hue turned by up to +-90 deg x c, saturation gain in [1 - c, 1 + c]"
        " (0 = off = paper)",
        ge=0.0,
        le=1.0,
    )
    trivial_augment: bool = spec(
        False,
        "TrivialAugmentWide's photometric operations (torchvision; no shear, shift or rotation: "
        "they would change the yaw a frame shows)",
    )
    erase: float = spec(
        0.0,
        "random erasing: probability of a noise rectangle (2-20 % of the frame)",
        ge=0.0,
        le=1.0,
    )
    input_size: tuple[int, int] = spec((224, 224), "network input (height, width)")
    freeze_blocks: int = spec(0, "freeze the stem and this many stages (-1: whole trunk)", ge=-1)
    seed: int = spec(0, "seed of initialisation, shuffling, augmentation and splitting")
    workers: int = spec(0, "data-loader worker processes", ge=0)
    threads: int = spec(0, "torch CPU threads per process (0: torch's default)", ge=0)
    device: str = spec(
        "auto", "auto (CUDA when present), cpu or cuda", choices=("auto", "cpu", "cuda")
    )
    finetune: str = spec("", "continue from this checkpoint (folder or .safetensors)")
    replay: str = spec("", "data set whose training split is mixed into fine-tuning")
    replay_share: float = spec(
        0.3, "share of replayed samples in each fine-tuning epoch", ge=0.0, lt=1.0
    )
    max_samples: int = spec(0, "use at most this many training samples (0: all)", ge=0)
    cache_copies: int = spec(
        0,
        "cache the frozen layers' outputs for this many augmented copies of each training "
        "image and train only the rest (0: augment and run every layer every epoch)",
        ge=0,
    )
    channels_last: bool = spec(
        True, "channels-last memory layout (much faster depthwise convs on CPU)"
    )
    heading: bool = spec(
        False,
        "learn the camera's yaw in heading_bin_deg bins (needs the manifest's yaw_deg): the "
        "export gives the three classes and the row bearing (vinenav.training.heading)",
    )
    heading_max_deg: float = spec(60.0, "heading bins span -max..max deg of yaw", gt=0.0, le=90.0)
    heading_bin_deg: float = spec(10.0, "width of a heading bin (deg)", gt=0.0, le=45.0)
    class_boundary_deg: float = spec(
        10.0, "heading models: |yaw| below this is 'center' (a multiple of heading_bin_deg)", gt=0.0
    )

    def __post_init__(self) -> None:
        if min(self.input_size) < 32:
            raise ConfigError(f"{list(self.input_size)} must be at least 32 x 32", key="input_size")


def load_train_config(
    path: str | Path | None,
    overrides: dict[str, Any],
    sets: Sequence[tuple[str, Any]] = (),
) -> TrainConfig:
    """The ``train:`` section of a vinenav YAML file (optional), then ``overrides`` (TrainConfig
    field names; None = not given), then dotted ``sets`` (``train.epochs``), validated."""
    given = [(f"train.{k}", v) for k, v in overrides.items() if v is not None]
    cfg: TrainConfig = load(path or None, ["train"], [*given, *sets])["train"]
    return cfg


def _optimizer(model: VineNet, cfg: TrainConfig) -> torch.optim.Optimizer:
    trunk = [p for p in model.trunk.parameters() if p.requires_grad]
    head = list(model.head.parameters())
    groups = [{"params": head, "lr": cfg.lr * cfg.head_lr_scale}]
    if trunk:
        groups.append({"params": trunk, "lr": cfg.lr})
    if cfg.optimizer == "rmsprop":
        # Keras' RMSprop (rho 0.9, eps 1e-7), as in the paper's TensorFlow setup.
        return torch.optim.RMSprop(
            groups, lr=cfg.lr, alpha=0.9, eps=1e-7, weight_decay=cfg.weight_decay
        )
    if cfg.optimizer == "adamw":
        return torch.optim.AdamW(groups, lr=cfg.lr, weight_decay=cfg.weight_decay)
    return torch.optim.SGD(groups, lr=cfg.lr, momentum=0.9, weight_decay=cfg.weight_decay)


def _items(cfg: TrainConfig) -> tuple[list[Item], list[Item], list[Any]]:
    """Training and validation items, and the samples that identify the data (for the hash)."""
    if not cfg.data:
        raise ConfigError("no data set given (a folder with manifest.csv)", key="data")
    train_s = load_split(cfg.data, "train", cfg.seed)
    val_s = load_split(cfg.data, "val", cfg.seed)
    if not train_s:
        raise DatasetError(f"{cfg.data}: the manifest has no 'train' samples")
    bins = _bins(cfg)
    train = items_of(cfg.data, train_s, bins)
    if cfg.max_samples and len(train) > cfg.max_samples:
        keep = np.random.default_rng(cfg.seed).permutation(len(train))[: cfg.max_samples]
        train = [train[int(i)] for i in sorted(keep)]
    if cfg.replay:
        old = items_of(cfg.replay, load_split(cfg.replay, "train", cfg.seed), bins)
        train = replay_mix(train, old, cfg.replay_share, cfg.seed)
    return train, items_of(cfg.data, val_s, bins), [*train_s, *val_s]


def _bins(cfg: TrainConfig) -> HeadingBins | None:
    if not cfg.heading:
        return None
    return HeadingBins(cfg.heading_max_deg, cfg.heading_bin_deg, cfg.class_boundary_deg)


def _model(cfg: TrainConfig, verbose: bool) -> tuple[VineNet, TrainConfig]:
    if cfg.finetune:
        ck = load_checkpoint(cfg.finetune)
        if verbose:
            log.info("fine-tuning %s from %s", ck.arch, cfg.finetune)
        ck.model.mirror_average = ck.model.mirror_average or cfg.mirror_average
        return ck.model, replace(cfg, arch=ck.arch, dropout=ck.dropout)
    bins = _bins(cfg)
    n_out = len(LABELS) if bins is None else bins.n
    model = build_model(
        cfg.arch, n_out, dropout=cfg.dropout, pretrained=cfg.pretrained, verbose=verbose
    )
    model.heading_bins = bins is not None
    model.mirror_average = cfg.mirror_average
    return model, cfg


def _labels(cfg: TrainConfig) -> list[str]:
    bins = _bins(cfg)
    return list(LABELS) if bins is None else bins.names()


def _groups(cfg: TrainConfig) -> list[list[int]]:
    """The outputs of each class (heading bins, or one output per class)."""
    bins = _bins(cfg)
    return [[k] for k in range(len(LABELS))] if bins is None else bins.groups()


def _evaluate(
    model: nn.Module, loader: DataLoader[Any], world: distributed.World, loss_fn: OutlierLoss
) -> tuple[float, float]:
    """Mean loss (outliers included) and accuracy (over the known targets) over every
    process's shard."""
    model.eval()
    loss_sum = correct = total = known = 0.0
    with torch.no_grad():
        for x, y in loader:
            x, y = x.to(world.device), y.to(world.device)
            logits = model(x)
            loss_sum += float(loss_fn(logits, y)) * y.numel()
            correct += float((logits.argmax(1) == y).sum())
            total += float(y.numel())
            known += float((y != OOD_LABEL).sum())
    loss_sum, correct, total, known = distributed.all_sum(world, [loss_sum, correct, total, known])
    if total == 0:
        return math.nan, math.nan
    return loss_sum / total, correct / known if known else math.nan


def train(cfg: TrainConfig) -> dict[str, Any]:
    """Train; returns the metrics written to ``metrics.json`` (on every rank)."""
    from tqdm import tqdm

    world = distributed.setup(cfg.device)
    try:
        return _train(cfg, world, tqdm)
    finally:
        distributed.teardown(world)


def _train(cfg: TrainConfig, world: distributed.World, tqdm: Any) -> dict[str, Any]:
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    start = time.monotonic()  # wall time includes feature caching
    train_items, val_items, samples = _items(cfg)
    model, cfg = _model(cfg, world.main)
    trainable = freeze_blocks(model, cfg.freeze_blocks)
    fmt = torch.channels_last if cfg.channels_last else torch.contiguous_format
    model.to(world.device)
    model.to(memory_format=fmt)
    if world.main:
        log.info(
            "%s: %d train %s, %d val; input %dx%d; %s trainable parameters; %d process(es) on %s",
            cfg.arch,
            len(train_items),
            class_counts(train_items),
            len(val_items),
            *cfg.input_size,
            f"{trainable:,}",
            world.size,
            world.device,
        )
    augment = Augment(
        cfg.zoom, cfg.brightness, cfg.mirror, cfg.colour, cfg.trivial_augment, cfg.erase
    )
    train_ds: ImageDataset | CachedFeatures
    val_ds: ImageDataset | CachedFeatures
    n_out = model.num_classes
    train_ds = ImageDataset(
        train_items, cfg.input_size, augment=augment, seed=cfg.seed, n_classes=n_out
    )
    val_ds = ImageDataset(val_items, cfg.input_size, n_classes=n_out)
    trained: nn.Module = model
    workers = cfg.workers
    if cfg.cache_copies:
        n_frozen = frozen_stage_count(model, cfg.freeze_blocks)
        if n_frozen == 0:
            raise ConfigError("needs frozen layers (freeze_blocks > 0 or -1)", key="cache_copies")
        prefix, trained = split_model(model, n_frozen)
        train_ds = cache_features(prefix, train_ds, cfg.cache_copies, world, fmt, tqdm)
        val_ds = cache_features(prefix, val_ds, 1, world, fmt, tqdm)
        workers = 0  # the features are in memory already
    per_rank = max(1, cfg.batch_size // world.size)
    sampler: DistributedSampler[Any] | None = None
    if world.distributed:
        sampler = DistributedSampler(train_ds, world.size, world.rank, shuffle=True, seed=cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    train_dl = DataLoader(
        train_ds,
        batch_size=per_rank,
        shuffle=sampler is None,
        sampler=sampler,
        num_workers=workers,
        generator=gen,
        drop_last=len(train_ds) >= 2 * per_rank * world.size,
    )
    # Validation shards without padding, so the summed accuracy counts each sample once.
    val_dl = DataLoader(
        Subset(val_ds, list(range(world.rank, len(val_ds), world.size))),
        batch_size=per_rank,
        num_workers=workers,
    )
    net: nn.Module = trained
    if world.distributed:
        net = nn.parallel.DistributedDataParallel(
            trained, device_ids=[world.device.index] if world.device.type == "cuda" else None
        )
    opt = _optimizer(model, cfg)
    steps = cfg.epochs * max(1, len(train_dl))
    sched = torch.optim.lr_scheduler.OneCycleLR(
        opt, max_lr=[g["lr"] for g in opt.param_groups], total_steps=steps, pct_start=0.15
    )
    loss_fn = OutlierLoss(_groups(cfg))
    history: list[dict[str, float]] = []
    out = Path(cfg.out)
    best_acc, best_epoch = -1.0, 0
    for epoch in range(cfg.epochs):
        net.train()
        train_ds.set_epoch(epoch)
        if sampler is not None:
            sampler.set_epoch(epoch)
        loss_sum = correct = total = known = 0.0
        bar = tqdm(train_dl, desc=f"epoch {epoch + 1}/{cfg.epochs}", disable=not world.main)
        for x, y in bar:
            x, y = x.to(world.device, memory_format=fmt), y.to(world.device)
            opt.zero_grad(set_to_none=True)
            logits = net(x)
            loss = loss_fn(logits, y)
            loss.backward()
            opt.step()
            sched.step()
            loss_sum += float(loss.detach()) * y.numel()
            correct += float((logits.argmax(1) == y).sum())
            total += float(y.numel())
            known += float((y != OOD_LABEL).sum())
            bar.set_postfix(loss=f"{loss_sum / total:.3f}", acc=f"{correct / max(known, 1.0):.3f}")
        loss_sum, correct, total, known = distributed.all_sum(
            world, [loss_sum, correct, total, known]
        )
        val_loss, val_acc = _evaluate(trained, val_dl, world, loss_fn)
        row = {
            "epoch": epoch + 1,
            "train_loss": loss_sum / max(total, 1.0),
            "train_accuracy": correct / max(known, 1.0),
            "val_loss": val_loss,
            "val_accuracy": val_acc,
            "seconds": time.monotonic() - start,
        }
        history.append(row)
        if world.main:
            log.info(
                "epoch %d: loss %.4f acc %.4f | val loss %.4f acc %.4f",
                epoch + 1,
                row["train_loss"],
                row["train_accuracy"],
                val_loss,
                val_acc,
            )
        # Keep the best validation epoch (the last one when there is no validation split).
        score = val_acc if not math.isnan(val_acc) else float(epoch)
        if score >= best_acc and world.main:
            best_acc, best_epoch = score, epoch + 1
            save_checkpoint(
                out,
                model,
                cfg.input_size,
                cfg.dropout,
                training=to_mapping(cfg),
                data_hash="",
                labels=_labels(cfg),
            )
        distributed.barrier(world)
    metrics: dict[str, Any] = {
        "arch": cfg.arch,
        "history": history,
        "best_epoch": best_epoch,
        "val_accuracy": history[best_epoch - 1]["val_accuracy"] if best_epoch else math.nan,
        "train_seconds": time.monotonic() - start,
        "world_size": world.size,
        "train_samples": len(train_items),
        "val_samples": len(val_items),
        "trainable_parameters": trainable,
    }
    if world.main:
        _finish(cfg, model, samples, metrics, out)
    distributed.barrier(world)
    return metrics


class CachedFeatures(Dataset[tuple[torch.Tensor, int]]):
    """Frozen-prefix outputs of ``copies`` augmented passes; epoch e reads copy e % copies."""

    def __init__(self, feats: list[torch.Tensor], labels: list[torch.Tensor]) -> None:
        self.feats = feats
        self.labels = labels
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return int(self.feats[0].shape[0])

    def __getitem__(self, index: int) -> tuple[torch.Tensor, int]:
        c = self.epoch % len(self.feats)
        return self.feats[c][index].float(), int(self.labels[c][index])


def cache_features(
    prefix: nn.Module,
    ds: ImageDataset,
    copies: int,
    world: distributed.World,
    fmt: torch.memory_format,
    tqdm: Any,
) -> CachedFeatures:
    """Run the frozen prefix once per copy (augmentation seeded by the copy number)."""
    prefix.eval()
    feats, labels = [], []
    for c in range(copies):
        ds.set_epoch(c)
        chunks, ys = [], []
        loader = DataLoader(ds, batch_size=64)
        desc = f"caching features {c + 1}/{copies}"
        with torch.no_grad():
            for x, y in tqdm(loader, desc=desc, disable=not world.main):
                out = prefix(x.to(world.device, memory_format=fmt))
                chunks.append(out.to("cpu", torch.float16).contiguous())
                ys.append(y)
        feats.append(torch.cat(chunks))
        labels.append(torch.cat(ys))
    return CachedFeatures(feats, labels)


def _finish(
    cfg: TrainConfig, model: VineNet, samples: list[Any], metrics: dict[str, Any], out: Path
) -> None:
    """Stamp the data hash into the best checkpoint and write config, metrics, plot."""
    from vinenav.training.models import load_checkpoint as _load

    digest = data_hash(cfg.data, samples)
    metrics["data_hash"] = digest
    best = _load(out)
    save_checkpoint(
        out, best.model, cfg.input_size, cfg.dropout, to_mapping(cfg), digest, labels=_labels(cfg)
    )
    text = yaml.safe_dump({"train": to_mapping(cfg)}, sort_keys=False, default_flow_style=None)
    # Temporary names, then renames (vinenav.io.outputs); `vinenav train` claimed them.
    write_text(out / "config.yaml", text, overwrite=True)
    write_text(out / "metrics.json", json.dumps(metrics, indent=2), overwrite=True)
    plot_history(metrics["history"], out / "history.png")
    log.info("wrote %s/model.safetensors (epoch %d), metrics.json", out, metrics["best_epoch"])


def plot_history(history: list[dict[str, float]], path: Path) -> None:
    from vinenav.viz.figure import figure

    epochs = [h["epoch"] for h in history]
    with figure(path, 1, 2, figsize=(9, 3.5), dpi=100) as (_, (a, b)):
        a.plot(epochs, [h["train_loss"] for h in history], "o-", label="train")
        a.plot(epochs, [h["val_loss"] for h in history], "s-", label="val")
        a.set(xlabel="epoch", ylabel="cross-entropy", title="loss")
        b.plot(epochs, [h["train_accuracy"] for h in history], "o-", label="train")
        b.plot(epochs, [h["val_accuracy"] for h in history], "s-", label="val")
        b.set(xlabel="epoch", ylabel="accuracy", title="accuracy", ylim=(0, 1.02))
        for ax in (a, b):
            ax.grid(alpha=0.3)
            ax.legend()
