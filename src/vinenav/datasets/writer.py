"""Writes auto-labelled frames into the data-set layout of :mod:`vinenav.datasets.layout`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from vinenav.core.types import LABELS
from vinenav.datasets.layout import (
    Sample,
    append_manifest,
    random_split,
    read_manifest,
    write_manifest,
)
from vinenav.io.outputs import write_bytes


class AutoLabelWriter:
    """``DIR/<label>/auto_<domain>_<n>.png`` plus one manifest row per frame (source "auto").

    Rows are appended as they come, so an interrupted run keeps what it labelled; an
    existing data set is added to, never overwritten.
    """

    def __init__(self, root: str | Path, domain: str = "") -> None:
        self.root = Path(root)
        self.domain = domain
        for label in LABELS:
            (self.root / label).mkdir(parents=True, exist_ok=True)
        existing = read_manifest(self.root) if (self.root / "manifest.csv").exists() else []
        self._n = len(existing)
        self.samples: list[Sample] = []

    def add(
        self,
        rgb: np.ndarray,
        label: str,
        time_s: float,
        d_px: float,
        yaw_deg: float | None = None,
        correct: bool | None = None,
    ) -> Sample:
        # A file already at the next name (a frame the manifest lost) is kept: the next free
        # number is taken instead (nothing is overwritten, vinenav.io.outputs).
        while True:
            stem = f"auto_{self.domain or 'field'}_{self._n:06d}.png"
            rel = f"{label}/{stem}"
            if not (self.root / rel).exists():
                break
            self._n += 1
        ok, data = cv2.imencode(".png", np.ascontiguousarray(rgb[:, :, ::-1]))
        if not ok:
            raise OSError(f"{self.root / rel}: cannot write image")
        write_bytes(self.root / rel, data.tobytes())
        sample = Sample(
            path=rel,
            label=label,
            source="auto",
            domain=self.domain,
            yaw_deg=yaw_deg,
            d_px=d_px,
            time_s=time_s,
            correct=correct,
        )
        append_manifest(self.root, [sample])
        self._n += 1
        self.samples.append(sample)
        return sample


def split_for_finetuning(root: str | Path, seed: int, val_fraction: float = 0.15) -> list[Sample]:
    """Give the auto-labels train/val splits (stratified, seeded); nothing is held out as test:
    the effect is measured on the vineyard's own labelled test set."""
    samples = read_manifest(root)
    split = random_split(samples, seed, (1.0 - val_fraction, val_fraction, 0.0))
    write_manifest(root, split)
    return split


def wrong_share(samples: Sequence[Sample]) -> float | None:
    """Share of auto-labels the simulator's truth disagrees with (None without any truth)."""
    judged = [s for s in samples if s.correct is not None]
    if not judged:
        return None
    return sum(1 for s in judged if not s.correct) / len(judged)
