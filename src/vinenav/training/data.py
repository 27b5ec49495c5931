"""Data-set samples as torch tensors, with the paper's zoom and brightness augmentation.

Every image goes through :func:`vinenav.cnn.preprocess.preprocess`, the same
function inference uses, after augmentation in uint8 RGB. Augmentation randomness comes
from (seed, epoch, index), so a run is reproducible whatever the worker layout.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
from torch.utils.data import Dataset

from vinenav.cnn.preprocess import IMAGENET_MEAN, IMAGENET_STD, preprocess
from vinenav.core.types import LABELS
from vinenav.datasets.layout import Sample, is_ood, random_split, read_manifest
from vinenav.errors import ConfigError, DatasetError

log = logging.getLogger(__name__)

#: Mirroring swaps what the camera looks at: a left view mirrored is a right view.
MIRROR = {"left": "right", "center": "center", "right": "left"}
#: The target index of an out-of-distribution frame: a uniform target over the classes.
OOD_LABEL = -1
#: TrivialAugmentWide's operations that move or warp the image: they would change the yaw
#: a frame shows (a shift of the vanishing point is a heading), so they are left out.
GEOMETRIC_OPS = ("ShearX", "ShearY", "TranslateX", "TranslateY", "Rotate")


@dataclass(frozen=True)
class Augment:
    """Random zoom (scale in [1 - zoom, 1 + zoom]), brightness (gain in [1 - b, 1 + b]) and
    colour (hue turned by up to +-90 deg x colour, saturation gain in [1 - c, 1 + c])."""

    zoom: float = 0.2
    brightness: float = 0.2
    mirror: bool = False  # horizontal flip with left <-> right swapped
    colour: float = 0.0  # other soils and leaf colours than the training vineyard's
    #: TrivialAugmentWide (torchvision) without its geometric operations: one photometric op
    #: (brightness, colour, contrast, sharpness, posterize, solarize, autocontrast, equalize)
    #: of random strength per image.
    trivial: bool = False
    erase: float = 0.0  # probability of random erasing: a rectangle (2-20 % of the frame) of noise

    def __post_init__(self) -> None:
        if not 0.0 <= self.erase <= 1.0:
            raise ConfigError(f"erase probability must be in [0, 1], got {self.erase}")

    @classmethod
    def from_training(cls, training: Mapping[str, Any]) -> Augment:
        """The augmentation of a training configuration (a checkpoint's ``training``
        mapping); defaults for the keys it lacks."""
        base = cls()
        return cls(
            zoom=float(training.get("zoom", base.zoom)),
            brightness=float(training.get("brightness", base.brightness)),
            mirror=bool(training.get("mirror", base.mirror)),
            colour=float(training.get("colour", base.colour)),
            trivial=bool(training.get("trivial_augment", base.trivial)),
            erase=float(training.get("erase", base.erase)),
        )

    def __call__(self, rgb: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, bool]:
        """The augmented image and whether it was mirrored."""
        h, w = rgb.shape[:2]
        if self.zoom > 0:
            scale = float(rng.uniform(1.0 - self.zoom, 1.0 + self.zoom))
            rgb = _zoom(rgb, scale, rng)
        if self.brightness > 0:
            gain = float(rng.uniform(1.0 - self.brightness, 1.0 + self.brightness))
            rgb = np.clip(rgb.astype(np.float32) * gain, 0, 255).astype(np.uint8)
        if self.colour > 0:
            hue = float(rng.uniform(-90.0, 90.0)) * self.colour
            sat = float(rng.uniform(1.0 - self.colour, 1.0 + self.colour))
            rgb = shift_colour(rgb, hue, sat)
        if self.trivial:
            rgb = trivial_augment(rgb, int(rng.integers(0, 2**31 - 1)))
        if self.erase > 0 and rng.random() < self.erase:
            rgb = random_erase(rgb, rng)
        mirrored = bool(self.mirror and rng.random() < 0.5)
        if mirrored:
            rgb = np.ascontiguousarray(rgb[:, ::-1])
        assert rgb.shape[:2] == (h, w)
        return rgb, mirrored


def _photometric_trivial() -> Any:
    from torchvision.transforms import TrivialAugmentWide

    class PhotometricTrivialAugment(TrivialAugmentWide):
        def _augmentation_space(self, num_bins: int) -> dict[str, tuple[torch.Tensor, bool]]:
            space: dict[str, tuple[torch.Tensor, bool]] = super()._augmentation_space(num_bins)
            return {k: v for k, v in space.items() if k not in GEOMETRIC_OPS}

    return PhotometricTrivialAugment()


_TRIVIAL: list[Any] = []


def trivial_augment(rgb: np.ndarray, seed: int) -> np.ndarray:
    """TrivialAugmentWide's photometric operations on H x W x 3 uint8, drawn from ``seed``
    (torch's global generator is forked, so training's own draws are untouched)."""
    if not _TRIVIAL:
        _TRIVIAL.append(_photometric_trivial())
    x = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        y = _TRIVIAL[0](x)
    return np.ascontiguousarray(y.permute(1, 2, 0).numpy())


def random_erase(
    rgb: np.ndarray,
    rng: np.random.Generator,
    area: tuple[float, float] = (0.02, 0.2),
    aspect: tuple[float, float] = (0.3, 3.3),
) -> np.ndarray:
    """A rectangle of ``area`` share of the frame (log-uniform aspect) replaced by noise."""
    h, w = rgb.shape[:2]
    share = float(rng.uniform(*area))
    ratio = math.exp(float(rng.uniform(math.log(aspect[0]), math.log(aspect[1]))))
    eh = min(h, max(1, round(math.sqrt(share * h * w * ratio))))
    ew = min(w, max(1, round(math.sqrt(share * h * w / ratio))))
    y = int(rng.integers(0, h - eh + 1))
    x = int(rng.integers(0, w - ew + 1))
    out = rgb.copy()
    out[y : y + eh, x : x + ew] = rng.integers(0, 256, (eh, ew, rgb.shape[2]), dtype=np.uint8)
    return out


def shift_colour(rgb: np.ndarray, hue_deg: float, saturation_gain: float) -> np.ndarray:
    """Turn the hue by ``hue_deg`` and scale the saturation; greys stay grey."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV).astype(np.float32)
    # OpenCV's 8-bit hue runs 0-180 for 0-360 deg.
    hsv[..., 0] = np.mod(np.rint(hsv[..., 0] + hue_deg / 2.0), 180.0)
    hsv[..., 1] = np.clip(np.rint(hsv[..., 1] * saturation_gain), 0.0, 255.0)
    return cv2.cvtColor(hsv.astype(np.uint8), cv2.COLOR_HSV2RGB)


def _zoom(rgb: np.ndarray, scale: float, rng: np.random.Generator) -> np.ndarray:
    """Zoom in (crop a random window of 1/scale) or out (shrink and pad by reflection)."""
    h, w = rgb.shape[:2]
    if scale >= 1.0:
        ch, cw = max(1, round(h / scale)), max(1, round(w / scale))
        y = int(rng.integers(0, h - ch + 1))
        x = int(rng.integers(0, w - cw + 1))
        return cv2.resize(rgb[y : y + ch, x : x + cw], (w, h), interpolation=cv2.INTER_LINEAR)
    sh, sw = max(1, round(h * scale)), max(1, round(w * scale))
    small = cv2.resize(rgb, (sw, sh), interpolation=cv2.INTER_AREA)
    top = (h - sh) // 2
    left = (w - sw) // 2
    return cv2.copyMakeBorder(small, top, h - sh - top, left, w - sw - left, cv2.BORDER_REFLECT_101)


def read_rgb(path: str | Path) -> np.ndarray:
    """An image file as H x W x 3 uint8 RGB."""
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise FileNotFoundError(f"{path}: cannot read image")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


@dataclass(frozen=True)
class Item:
    path: Path
    label: int


def items_of(root: str | Path, samples: Sequence[Sample], bins: Any = None) -> list[Item]:
    """Items with class indices, or with the yaw bin of ``bins``
    (:class:`vinenav.training.heading.HeadingBins`: the manifest's yaw_deg must be known);
    out-of-distribution frames (:func:`vinenav.datasets.layout.is_ood`) get
    :data:`OOD_LABEL`."""
    root = Path(root)
    if bins is None:
        return [
            Item(root / s.path, OOD_LABEL if is_ood(s) else LABELS.index(s.label)) for s in samples
        ]
    missing = [s.path for s in samples if s.yaw_deg is None and not is_ood(s)]
    if missing:
        raise DatasetError(
            f"{root}: heading training needs yaw_deg for every sample; {len(missing)} lack it "
            f"(first: {missing[0]})"
        )
    return [
        Item(root / s.path, OOD_LABEL if is_ood(s) else bins.index(float(s.yaw_deg or 0.0)))
        for s in samples
    ]


def load_split(root: str | Path, split: str, seed: int = 0) -> list[Sample]:
    """The samples of ``split``; a data set without any split column is split 70/15/15."""
    samples = read_manifest(root)
    if not samples:
        raise DatasetError(f"{root}: the manifest has no samples")
    if all(s.split == "" for s in samples):
        log.info("%s: no split in the manifest, splitting 70/15/15 with seed %d", root, seed)
        samples = random_split(samples, seed)
    chosen = [s for s in samples if s.split == split]
    return chosen


class ImageDataset(Dataset[tuple[torch.Tensor, int]]):
    """Items as (3 x H x W float32 tensor, class index)."""

    def __init__(
        self,
        items: Sequence[Item],
        size_hw: Sequence[int],
        mean: Sequence[float] = IMAGENET_MEAN,
        std: Sequence[float] = IMAGENET_STD,
        augment: Augment | None = None,
        seed: int = 0,
        n_classes: int = len(LABELS),
    ) -> None:
        self.items = list(items)
        #: 3 classes, or heading bins ordered left-turned to right-turned (mirror = reversed).
        self.n_classes = n_classes
        self.size_hw = (int(size_hw[0]), int(size_hw[1]))
        self.mean = tuple(mean)
        self.std = tuple(std)
        self.augment = augment
        self.seed = seed
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, index: int) -> tuple[torch.Tensor, int]:
        item = self.items[index]
        rgb = read_rgb(item.path)
        label = item.label
        if self.augment is not None:
            rng = np.random.default_rng((self.seed, self.epoch, index))
            rgb, mirrored = self.augment(rgb, rng)
            if mirrored and label != OOD_LABEL:  # left <-> right, for classes and bins alike
                label = self.n_classes - 1 - label
        x = preprocess(rgb, self.size_hw, self.mean, self.std)[0]
        return torch.from_numpy(x), label


def replay_mix(new: Sequence[Item], old: Sequence[Item], share: float, seed: int) -> list[Item]:
    """``new`` plus old items drawn without replacement so they make ``share`` of the result."""
    if not 0.0 <= share < 1.0:
        raise ConfigError(f"replay share must be in [0, 1), got {share}")
    if not new:
        raise DatasetError("fine-tuning needs new training samples, found none")
    want = round(share / (1.0 - share) * len(new))
    rng = np.random.default_rng(seed)
    take = rng.permutation(len(old))[: min(want, len(old))]
    if want > len(old):
        log.warning("replay: wanted %d old samples, only %d available", want, len(old))
    return list(new) + [old[int(i)] for i in take]


def class_counts(items: Sequence[Item]) -> dict[str, int]:
    n_ood = sum(1 for i in items if i.label == OOD_LABEL)
    counts = np.bincount([i.label for i in items if i.label != OOD_LABEL], minlength=len(LABELS))
    extra = {"ood": n_ood} if n_ood else {}
    if counts.size != len(LABELS):  # heading bins
        return {**{f"bin{k}": int(c) for k, c in enumerate(counts)}, **extra}
    return {**{name: int(c) for name, c in zip(LABELS, counts, strict=True)}, **extra}


class OutlierLoss(torch.nn.Module):
    """Cross-entropy on the known targets; for :data:`OOD_LABEL` targets (outlier exposure)
    the cross-entropy against a uniform distribution over the classes, a class's probability
    being the sum over its outputs (``groups``: the output indices of each class, e.g. the
    heading bins of left, center and right). Its minimum for an outlier is log(n classes),
    reached when every class has the same probability. The mean over the batch."""

    def __init__(self, groups: Sequence[Sequence[int]]) -> None:
        super().__init__()
        self.groups = [list(g) for g in groups]
        if not self.groups or any(not g for g in self.groups):
            raise ConfigError(f"every class needs at least one output, got {self.groups}")

    def forward(self, logits: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        known = y != OOD_LABEL
        total = logits.new_zeros(())
        if bool(known.any()):
            total = total + torch.nn.functional.cross_entropy(
                logits[known], y[known], reduction="sum"
            )
        if bool((~known).any()):
            logp = torch.log_softmax(logits[~known], dim=1)
            per_class = torch.stack([torch.logsumexp(logp[:, g], dim=1) for g in self.groups], 1)
            total = total - per_class.mean(dim=1).sum()
        return total / max(int(y.numel()), 1)
