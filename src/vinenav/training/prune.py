"""Structured channel pruning (torch-pruning) and a short fine-tune on the training split.

Whole convolution channels are removed, so the pruned network is a smaller dense
network: fewer FLOPs on any runtime, no sparse kernels needed. The output layer is
never pruned (it must keep one unit per class).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from vinenav.core.types import LABELS
from vinenav.errors import PruneError


def count_macs_params(model: nn.Module, input_size: Sequence[int]) -> tuple[int, int]:
    """Multiply-accumulates of one forward pass at ``input_size`` and the parameter count."""
    import torch_pruning as tp

    x = torch.zeros(1, 3, int(input_size[0]), int(input_size[1]))
    was_training = model.training
    model.eval()
    macs, params = tp.utils.count_ops_and_params(model, x)
    model.train(was_training)
    return int(macs), int(params)


def output_layer(model: nn.Module) -> nn.Linear:
    """The last ``nn.Linear`` with one unit per class: kept whole."""
    last = [m for m in model.modules() if isinstance(m, nn.Linear)]
    if not last or last[-1].out_features != len(LABELS):
        raise PruneError(f"the model has no final nn.Linear with {len(LABELS)} outputs to keep")
    return last[-1]


def prune_channels(
    model: nn.Module, ratio: float, input_size: Sequence[int], round_to: int = 8
) -> dict[str, Any]:
    """Remove ``ratio`` of the channels of every prunable layer group, in place.

    Channels are ranked by the L2 norm of their weights (torch-pruning groups the
    coupled layers: depthwise convolutions, residual adds, batch norms). ``round_to``
    keeps channel counts multiples of 8, which SIMD kernels like. Returns MACs and
    parameter counts before and after.
    """
    import torch_pruning as tp

    if not 0.0 < ratio < 1.0:
        raise PruneError(f"pruning ratio must be in (0, 1), got {ratio}")
    macs0, params0 = count_macs_params(model, input_size)
    keep = output_layer(model)
    model.eval()
    x = torch.zeros(1, 3, int(input_size[0]), int(input_size[1]))
    # The dependency graph is traced through one plain pass (no mirror-averaging batch).
    mirror = bool(getattr(model, "mirror_average", False))
    if mirror:
        model.mirror_average = False  # type: ignore[assignment]
    try:
        pruner = tp.pruner.BasePruner(
            model,
            x,
            importance=tp.importance.GroupMagnitudeImportance(p=2),
            pruning_ratio=ratio,
            ignored_layers=[keep],
            round_to=round_to,
        )
        pruner.step()
    finally:
        if mirror:
            model.mirror_average = True  # type: ignore[assignment]
    macs1, params1 = count_macs_params(model, input_size)
    if isinstance(getattr(model, "frozen", None), list):
        model.frozen = []  # type: ignore[assignment]  # VineNet: fine-tune every layer
    for p in model.parameters():
        p.requires_grad_(True)
    return {
        "ratio": ratio,
        "round_to": round_to,
        "macs_before": macs0,
        "macs_after": macs1,
        "params_before": params0,
        "params_after": params1,
        "macs_reduction": 1.0 - macs1 / macs0,
        "params_reduction": 1.0 - params1 / params0,
    }


def fine_tune(
    model: nn.Module,
    data_dir: str | Path,
    input_size: Sequence[int],
    mean: Sequence[float],
    std: Sequence[float],
    steps: int = 100,
    batch_size: int = 16,
    lr: float = 3e-4,
    seed: int = 0,
    progress: bool = True,
    bn_batches: int = 8,
    freeze: int = 0,
    augment: Any = None,
) -> dict[str, Any]:
    """A recovery fine-tune on the training split.

    First ``bn_batches`` forward passes re-estimate the batch-norm statistics (pruning
    changed every layer's input, so the stored ones are off; this costs no gradients),
    then ``steps`` Adam steps with cosine decay (0: statistics only). ``freeze`` > 0 keeps
    the stem and that many trunk stages fixed during the steps (a VineNet; the backward
    pass through the high-resolution stages is the costly part on a CPU). Uses the
    trainer's data pipeline (same preprocessing; ``augment``, an
    :class:`~vinenav.training.data.Augment`, for the steps, by default the paper's zoom and
    brightness; none for the statistics). Returns the mean loss of the first and last tenth
    of the steps.
    """
    from torch.utils.data import DataLoader, RandomSampler

    from vinenav.training.data import Augment, ImageDataset, items_of, load_split

    if steps < 0 or batch_size < 1 or bn_batches < 0:
        raise PruneError(
            f"fine-tune needs steps >= 0, batch_size >= 1 and bn_batches >= 0, "
            f"got {steps}, {batch_size}, {bn_batches}"
        )
    samples = load_split(data_dir, "train", seed)
    if not samples:
        raise PruneError(f"{data_dir}: no 'train' images to fine-tune on")
    items = items_of(data_dir, samples)

    def loader(augment: Augment | None, n_batches: int) -> DataLoader[Any]:
        ds = ImageDataset(items, input_size, mean, std, augment, seed=seed)
        gen = torch.Generator().manual_seed(seed)
        n = n_batches * batch_size
        sampler = RandomSampler(ds, replacement=True, num_samples=n, generator=gen)
        return DataLoader(ds, batch_size=batch_size, sampler=sampler, drop_last=True)

    if bn_batches > 0:
        recalibrate_bn(model, (x for x, _ in loader(None, bn_batches)))
    losses: list[float] = [float("nan")]
    if steps > 0:
        aug = Augment() if augment is None else augment
        losses = _train_steps(model, loader(aug, steps), steps, lr, freeze, progress)
    tenth = max(1, len(losses) // 10)
    return {
        "steps": steps,
        "batch_size": batch_size,
        "lr": lr,
        "images": steps * batch_size,
        "bn_batches": bn_batches,
        "freeze": freeze,
        "loss_first": float(np.mean(losses[:tenth])),
        "loss_last": float(np.mean(losses[-tenth:])),
    }


def _train_steps(
    model: nn.Module, batches: Iterable[Any], steps: int, lr: float, freeze: int, progress: bool
) -> list[float]:
    from tqdm import tqdm

    if freeze > 0:
        from vinenav.training.models import VineNet, freeze_blocks

        if not isinstance(model, VineNet):
            raise PruneError("freeze needs a VineNet (trunk + head)")
        freeze_blocks(model, freeze)
    opt = torch.optim.Adam([p for p in model.parameters() if p.requires_grad], lr=lr)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda i: 0.5 * (1.0 + math.cos(math.pi * min(i, steps) / steps))
    )
    losses: list[float] = []
    model.train()
    for x, y in tqdm(batches, total=steps, desc="fine-tune", disable=not progress, leave=False):
        opt.zero_grad(set_to_none=True)
        loss = nn.functional.cross_entropy(model(x), y)
        loss.backward()
        opt.step()
        sched.step()
        losses.append(float(loss.detach()))
    model.eval()
    if freeze > 0:
        for p in model.parameters():
            p.requires_grad_(True)
        model.frozen = []  # type: ignore[assignment]
    return losses


def recalibrate_bn(model: nn.Module, batches: Iterable[torch.Tensor]) -> int:
    """Replace every batch norm's running statistics by their average over ``batches``."""
    norms = [m for m in model.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]
    saved = [m.momentum for m in norms]
    for m in norms:
        m.reset_running_stats()
        m.momentum = None  # cumulative average over the batches below
    model.train()
    n = 0
    with torch.no_grad():
        for x in batches:
            model(x)
            n += 1
    for m, momentum in zip(norms, saved, strict=True):
        m.momentum = momentum
    model.eval()
    return n
