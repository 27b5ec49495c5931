"""Frames from field videos, the paper's way: of every N consecutive frames keep the
sharpest, measured by the variance of the Laplacian (numpy/OpenCV only)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from vinenav.core.types import LABELS
from vinenav.datasets.layout import Sample, append_manifest
from vinenav.datasets.sharpness import sharpness
from vinenav.errors import DatasetError


def read_frames(video: str | Path) -> Iterator[np.ndarray]:
    """The video's frames (BGR) through OpenCV's VideoCapture."""
    cap = cv2.VideoCapture(str(video))
    if not cap.isOpened():
        raise FileNotFoundError(f"{video}: cannot open video")
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                return
            yield frame
    finally:
        cap.release()


def sharpest_indices(scores: list[float], every: int) -> list[int]:
    """Index of the highest score in each group of ``every`` (a short last group counts)."""
    if every < 1:
        raise DatasetError(f"every must be at least 1, got {every}")
    return [
        start + int(np.argmax(scores[start : start + every]))
        for start in range(0, len(scores), every)
    ]


def frames_from_video(
    video: str | Path, label: str, out: str | Path, every: int = 6, domain: str = ""
) -> list[Sample]:
    """Write the sharpest frame of each group of ``every`` to ``out/label/`` and append
    them to the manifest."""
    if label not in LABELS:
        raise DatasetError(f"label {label!r} is not one of {', '.join(LABELS)}")
    if every < 1:
        raise DatasetError(f"every must be at least 1, got {every}")
    video = Path(video)
    out = Path(out)
    (out / label).mkdir(parents=True, exist_ok=True)
    cap = cv2.VideoCapture(str(video))
    fps = cap.get(cv2.CAP_PROP_FPS) if cap.isOpened() else 0.0
    cap.release()
    samples: list[Sample] = []
    group: list[tuple[float, int, np.ndarray]] = []

    def flush() -> None:
        score, index, frame = max(group, key=lambda g: g[0])
        rel = f"{label}/{video.stem}_{index:06d}.png"
        cv2.imwrite(str(out / rel), frame)
        t = index / fps if fps > 0 else None
        samples.append(Sample(rel, label, "video", domain, time_s=t))
        group.clear()

    count = 0
    for index, frame in enumerate(read_frames(video)):
        # Keep only the group's frames in memory: 1080p videos are long.
        group.append((sharpness(frame, "bgr"), index, frame))
        count += 1
        if len(group) == every:
            flush()
    if group:
        flush()
    if count == 0:
        raise DatasetError(f"{video}: no frames could be read")
    append_manifest(out, samples)
    return samples
