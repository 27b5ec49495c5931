"""The CNN backup's networks: a timm trunk with the paper's head, and checkpoints.

The paper replaces MobileNet's classifier with global average pooling, Dense 256 + ReLU
(+ dropout) and Dense 3. Every architecture here gets that same head so Table 3 compares
trunks only. Checkpoints are safetensors files whose metadata carries what inference
needs (arch, labels, input size, mean/std), so a lone ``model.safetensors`` is enough.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import nn

from vinenav.cnn.preprocess import IMAGENET_MEAN, IMAGENET_STD
from vinenav.core.types import LABELS
from vinenav.errors import ConfigError, ModelError
from vinenav.training.data import MIRROR

log = logging.getLogger(__name__)

#: The paper's Table 3 networks (timm names); efficientnet_lite0 is the default here
#: because it has ImageNet weights that install offline from PyPI.
ARCHS: tuple[str, ...] = (
    "mobilenetv1_100",
    "efficientnet_lite0",
    "mobilenetv2_100",
    "efficientnet_b0",
    "efficientnet_b1",
    "resnet50",
    "densenet121",
)
DEFAULT_ARCH = "efficientnet_lite0"
HEAD_WIDTH = 256
CHECKPOINT_NAME = "model.safetensors"


#: Class index of each class's mirror image (left <-> right) in :data:`LABELS` order.
MIRROR_ORDER: list[int] = [LABELS.index(MIRROR[c]) for c in LABELS]


class VineNet(nn.Module):
    """timm trunk (global average pooling, no classifier) + Dense 256 + ReLU + Dropout + Dense.

    With ``mirror_average`` on, inference (eval mode) averages the logits of the frame and of
    its mirror image with left and right swapped: an exactly mirror-symmetric classifier (a
    left view mirrored is a right view) at twice the compute. Training always runs one pass.
    """

    def __init__(
        self,
        arch: str,
        trunk: nn.Module,
        num_classes: int,
        dropout: float,
        mirror_average: bool = False,
    ) -> None:
        super().__init__()
        self.arch = arch
        self.num_classes = num_classes
        self.trunk = trunk
        width = int(getattr(trunk, "num_features"))  # noqa: B009 - timm attribute
        self.head = nn.Sequential(
            nn.Linear(width, HEAD_WIDTH),
            nn.ReLU(inplace=True),
            nn.Dropout(dropout),
            nn.Linear(HEAD_WIDTH, num_classes),
        )
        self.frozen: list[nn.Module] = []
        #: The outputs are yaw bins (vinenav.training.heading), symmetric under mirroring.
        self.heading_bins = False
        self.mirror_average = mirror_average

    @property
    def mirror_average(self) -> bool:
        return self._mirror_average

    @mirror_average.setter
    def mirror_average(self, on: bool) -> None:
        if on and self.num_classes != len(LABELS) and not self.heading_bins:
            raise ValueError(
                f"mirror averaging needs the {len(LABELS)} classes {LABELS}, not {self.num_classes}"
            )
        self._mirror_average = bool(on)

    @property
    def mirror_order(self) -> list[int]:
        """Output index of each output's mirror image: left <-> right for the three classes,
        the reversed order for heading bins (ordered from left-turned to right-turned)."""
        if self.num_classes == len(LABELS):
            return MIRROR_ORDER
        return list(range(self.num_classes - 1, -1, -1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self._mirror_average and not self.training:
            n = x.shape[0]
            both = self.head(self.trunk(torch.cat([x, torch.flip(x, dims=[3])])))
            return (both[:n] + both[n:, self.mirror_order]) / 2
        return self.head(self.trunk(x))

    def train(self, mode: bool = True) -> VineNet:
        super().train(mode)
        # Frozen layers keep their ImageNet batch-norm statistics.
        for module in self.frozen:
            module.eval()
        return self


def _check_arch(arch: str) -> None:
    if arch not in ARCHS:
        raise ConfigError(f"unknown architecture {arch!r} (choose from: {', '.join(ARCHS)})")


def build_model(
    arch: str = DEFAULT_ARCH,
    num_classes: int = len(LABELS),
    dropout: float = 0.2,
    pretrained: str | Path | bool | None = None,
    verbose: bool = True,
) -> VineNet:
    """A :class:`VineNet` for ``arch``.

    ``pretrained``: None (random init: "starting from scratch"), ``"imagenet"`` (offline
    weights where vinenav has them, else timm's hub), ``True`` (timm's hub), or a path to
    a safetensors / timm state-dict file for the trunk.
    """
    import timm

    _check_arch(arch)
    if num_classes < 1:
        raise ConfigError(f"num_classes must be at least 1, got {num_classes}")
    if not 0.0 <= dropout < 1.0:
        raise ConfigError(f"dropout must be in [0, 1), got {dropout}")
    trunk = timm.create_model(arch, pretrained=False, num_classes=0, global_pool="avg")
    model = VineNet(arch, trunk, num_classes, dropout)
    from vinenav.training.weights import load_pretrained

    source = load_pretrained(trunk, arch, pretrained)
    if verbose:
        log.info("%s: %s", arch, source)
    return model


def trunk_stages(trunk: nn.Module) -> list[nn.Module]:
    """The trunk's stages in order, stem first (for freezing and feature maps)."""
    trunk_: Any = trunk  # timm's attributes are dynamic
    if hasattr(trunk, "blocks"):  # timm MobileNet / EfficientNet family
        stem = nn.ModuleList([trunk_.conv_stem, trunk_.bn1])
        tail = [trunk_.conv_head, trunk_.bn2] if hasattr(trunk, "conv_head") else []
        return [stem, *trunk_.blocks, *([nn.ModuleList(tail)] if tail else [])]
    if hasattr(trunk, "layer1"):  # ResNet
        stem = nn.ModuleList([trunk_.conv1, trunk_.bn1, trunk_.act1, trunk_.maxpool])
        return [stem, trunk_.layer1, trunk_.layer2, trunk_.layer3, trunk_.layer4]
    if hasattr(trunk, "features"):  # DenseNet
        children = list(trunk_.features.children())
        return [nn.ModuleList(children[:4]), *children[4:]]
    raise ValueError(f"do not know the stages of {type(trunk).__name__}")


def frozen_stage_count(model: VineNet, n: int) -> int:
    """How many stages ``freeze_blocks(model, n)`` freezes."""
    stages = len(trunk_stages(model.trunk))
    return stages if n < 0 else min(n + 1, stages) if n > 0 else 0


def _flat(modules: Sequence[nn.Module]) -> list[nn.Module]:
    out: list[nn.Module] = []
    for m in modules:
        out.extend(m if isinstance(m, nn.ModuleList) else [m])
    return out


class _Suffix(nn.Module):
    """The trunk's stages after the frozen ones, its pooling and the head."""

    def __init__(self, model: VineNet, stages: Sequence[nn.Module]) -> None:
        super().__init__()
        self.stages = nn.Sequential(*_flat(stages))
        self.pool = getattr(model.trunk, "global_pool")  # noqa: B009 - timm attribute
        self.head = model.head

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.pool(self.stages(x)))


def split_model(model: VineNet, n_stages: int) -> tuple[nn.Sequential, nn.Module]:
    """(prefix, suffix) with ``suffix(prefix(x)) == model(x)``; both share ``model``'s
    modules, so training the suffix trains the model. Used to cache the frozen prefix's
    features once instead of recomputing them every epoch."""
    stages = trunk_stages(model.trunk)
    return nn.Sequential(*_flat(stages[:n_stages])), _Suffix(model, stages[n_stages:])


def freeze_blocks(model: VineNet, n: int) -> int:
    """Freeze the stem and the first ``n`` stages after it (``n < 0``: the whole trunk).

    Returns the number of parameters left trainable.
    """
    stages = trunk_stages(model.trunk)
    count = frozen_stage_count(model, n)
    model.frozen = list(stages[:count])
    for module in model.frozen:
        for p in module.parameters():
            p.requires_grad_(False)
    model.train(model.training)
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def feature_layers(model: VineNet) -> dict[str, nn.Module]:
    """The paper's three depths: after the first convolution, midway, before pooling."""
    stages = trunk_stages(model.trunk)
    picked = {"first": stages[0], "middle": stages[len(stages) // 2], "last": stages[-1]}
    # A stem or tail is a ModuleList that is never called itself: take its last member,
    # whose output is the stage's (hooks and Grad-CAM need a module that runs).
    return {k: m[-1] if isinstance(m, nn.ModuleList) else m for k, m in picked.items()}


def count_parameters(model: nn.Module, include_bn_stats: bool = True) -> int:
    """Parameters, plus batch-norm running means/variances as Keras counts them."""
    n = sum(p.numel() for p in model.parameters())
    if include_bn_stats:
        n += sum(b.numel() for name, b in model.named_buffers() if "running_" in name)
    return n


@dataclass(frozen=True)
class Checkpoint:
    """A trained model and what inference needs to feed it."""

    model: VineNet
    arch: str
    input_size: tuple[int, int]
    labels: tuple[str, ...] = LABELS
    mean: tuple[float, float, float] = IMAGENET_MEAN
    std: tuple[float, float, float] = IMAGENET_STD
    dropout: float = 0.2
    training: dict[str, Any] = field(default_factory=dict)
    data_hash: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)


def save_checkpoint(
    path: str | Path,
    model: VineNet,
    input_size: Sequence[int],
    dropout: float,
    training: dict[str, Any] | None = None,
    data_hash: str = "",
    mean: Sequence[float] = IMAGENET_MEAN,
    std: Sequence[float] = IMAGENET_STD,
    labels: Sequence[str] = LABELS,
) -> Path:
    """Write ``path`` (a .safetensors file, or a folder that gets ``model.safetensors``)."""
    from safetensors.torch import save_file

    path = Path(path)
    if path.suffix != ".safetensors":
        path = path / CHECKPOINT_NAME
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {
        "format": "vinenav-classifier-1",
        "arch": model.arch,
        "labels": json.dumps(list(labels)),
        "input_size": json.dumps([int(v) for v in input_size]),
        "mean": json.dumps([float(v) for v in mean]),
        "std": json.dumps([float(v) for v in std]),
        "dropout": json.dumps(float(dropout)),
        "training": json.dumps(training or {}),
        "data_hash": data_hash,
        "mirror_average": json.dumps(bool(model.mirror_average)),
    }
    state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    from vinenav.io.outputs import atomic_output

    # Temporary name, then rename (the output rule): the best-epoch checkpoint a run keeps
    # replacing is never half written; the command has claimed the path already.
    with atomic_output(path, overwrite=True) as temporary:
        save_file(state, str(temporary), metadata=meta)
    return path


def resolve_checkpoint(path: str | Path) -> Path:
    """``path`` itself if it is a .safetensors file, else ``path/model.safetensors``."""
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such checkpoint")
    if path.suffix != ".safetensors":
        raise ModelError(f"{path}: checkpoints are .safetensors files (pickles are not loaded)")
    return path


def load_checkpoint(path: str | Path) -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint` (a file or its folder)."""
    from safetensors import safe_open
    from safetensors.torch import load_file

    file = resolve_checkpoint(path)
    with safe_open(str(file), framework="pt") as fh:
        meta = fh.metadata() or {}
    if meta.get("format") != "vinenav-classifier-1":
        raise ModelError(f"{file}: not a vinenav classifier checkpoint (no vinenav metadata)")
    labels = tuple(json.loads(meta["labels"]))
    dropout = float(json.loads(meta.get("dropout", "0.2")))
    model = build_model(meta["arch"], len(labels), dropout, pretrained=None, verbose=False)
    missing, unexpected = model.load_state_dict(load_file(str(file)), strict=False)
    if missing or unexpected:
        raise ModelError(
            f"{file}: tensors do not match {meta['arch']} "
            f"(missing {len(missing)}, unexpected {len(unexpected)})"
        )
    training = json.loads(meta.get("training", "{}"))
    model.heading_bins = bool(training.get("heading", False))
    model.mirror_average = bool(json.loads(meta.get("mirror_average", "false")))
    model.eval()
    metrics_file = file.parent / "metrics.json"
    metrics = json.loads(metrics_file.read_text()) if metrics_file.exists() else {}
    size = json.loads(meta["input_size"])
    mean = json.loads(meta["mean"])
    std = json.loads(meta["std"])
    return Checkpoint(
        model=model,
        arch=meta["arch"],
        input_size=(int(size[0]), int(size[1])),
        labels=labels,
        mean=(float(mean[0]), float(mean[1]), float(mean[2])),
        std=(float(std[0]), float(std[1]), float(std[2])),
        dropout=dropout,
        training=training,
        data_hash=meta.get("data_hash", ""),
        metrics=metrics,
    )
