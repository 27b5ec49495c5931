"""Tiny image data sets for the classifier tests, written into tmp_path."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest

from vinenav.core.types import LABELS
from vinenav.datasets.layout import Sample, random_split, write_manifest

# Where the bright "row end" sits for each class: the camera looking left of the row sees
# the vanishing point on the right of the image, and so on. Enough to learn in a few steps.
_COLUMN = {"left": 0.8, "center": 0.5, "right": 0.2}


def make_dataset(
    root: Path,
    per_class: int = 8,
    size: tuple[int, int] = (48, 64),
    seed: int = 0,
    domains: tuple[str, ...] = ("a",),
    split: bool = True,
) -> list[Sample]:
    rng = np.random.default_rng(seed)
    h, w = size
    samples = []
    for label in LABELS:
        (root / label).mkdir(parents=True, exist_ok=True)
        for i in range(per_class):
            domain = domains[i % len(domains)]
            img = rng.integers(0, 60, size=(h, w, 3), dtype=np.uint8)
            x = int(_COLUMN[label] * w + rng.integers(-2, 3))
            img[:, max(0, x - 4) : x + 4] = (230, 230, 200)
            rel = f"{label}/{domain}_{i:04d}.png"
            cv2.imwrite(str(root / rel), img[:, :, ::-1])
            samples.append(Sample(path=rel, label=label, source="sim", domain=domain))
    if split:
        samples = random_split(samples, seed)
    write_manifest(root, samples)
    return samples


@pytest.fixture
def tiny_dataset(tmp_path: Path) -> Callable[..., Path]:
    def build(name: str = "data", **kw: object) -> Path:
        root = tmp_path / name
        make_dataset(root, **kw)  # type: ignore[arg-type]
        return root

    return build
