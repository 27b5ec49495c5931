"""Frames from field videos, the paper's way: of every N consecutive frames keep the
sharpest, measured by the variance of the Laplacian (numpy/OpenCV only)."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from vinenav.core.types import LABELS
from vinenav.datasets.layout import (
    MANIFEST,
    Sample,
    append_manifest,
    read_manifest,
    write_manifest,
)
from vinenav.datasets.sharpness import sharpness
from vinenav.errors import DatasetError, OutputError
from vinenav.io.outputs import OVERWRITE_HINT, write_bytes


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


def earlier_frames(video: str | Path, label: str, out: str | Path) -> list[str]:
    """The data-set paths (``label/STEM_NNNNNN.png``) of frames an earlier run took from a
    video of this name, on disk or in the manifest."""
    stem = Path(video).stem
    out = Path(out)
    own = re.compile(rf"{re.escape(label)}/{re.escape(stem)}_\d{{6}}\.png")
    found = set()
    if (out / label).is_dir():
        found |= {f"{label}/{p.name}" for p in (out / label).iterdir()}
    if (out / MANIFEST).is_file():
        found |= {s.path for s in read_manifest(out)}
    return sorted(p for p in found if own.fullmatch(p))


def frames_from_video(
    video: str | Path,
    label: str,
    out: str | Path,
    every: int = 6,
    domain: str = "",
    overwrite: bool = False,
) -> list[Sample]:
    """Write the sharpest frame of each group of ``every`` to ``out/label/`` and append
    them to the manifest.

    The data set is added to; frames an earlier run took from a video of the same name are
    refused (before any work) unless ``overwrite``, which replaces them and their manifest
    rows (the output rule, :mod:`vinenav.io.outputs`)."""
    if label not in LABELS:
        raise DatasetError(f"label {label!r} is not one of {', '.join(LABELS)}")
    if every < 1:
        raise DatasetError(f"every must be at least 1, got {every}")
    video = Path(video)
    out = Path(out)
    earlier = earlier_frames(video, label, out)
    if earlier and not overwrite:
        raise OutputError(
            f"{out} already holds {len(earlier)} frame(s) of {video.name} ({earlier[0]} ...); "
            f"{OVERWRITE_HINT}"
        )
    (out / label).mkdir(parents=True, exist_ok=True)
    cap = cv2.VideoCapture(str(video))
    fps = cap.get(cv2.CAP_PROP_FPS) if cap.isOpened() else 0.0
    cap.release()
    samples: list[Sample] = []
    group: list[tuple[float, int, np.ndarray]] = []

    def flush() -> None:
        score, index, frame = max(group, key=lambda g: g[0])
        rel = f"{label}/{video.stem}_{index:06d}.png"
        ok, data = cv2.imencode(".png", frame)
        if not ok:
            raise DatasetError(f"{out / rel}: cannot encode the frame as PNG")
        # Temporary name, then rename; never the video itself.
        write_bytes(out / rel, data.tobytes(), overwrite=overwrite, inputs=[video])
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
    if earlier:  # --overwrite: the new rows replace those of the same frames
        new = {s.path for s in samples}
        kept = (
            [s for s in read_manifest(out) if s.path not in new]
            if (out / MANIFEST).is_file()
            else []
        )
        write_manifest(out, kept + samples)
    else:
        append_manifest(out, samples)
    return samples
