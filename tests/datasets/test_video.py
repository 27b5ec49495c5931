"""Sharpest-of-N frame selection on a video written with OpenCV."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from vinenav.datasets.layout import read_manifest
from vinenav.datasets.video import frames_from_video, sharpest_indices
from vinenav.errors import DatasetError

SHARP = {2, 9, 13}


def write_video(path: Path, n: int = 14, sharp: set[int] = SHARP) -> None:
    rng = np.random.default_rng(0)
    base = np.kron(rng.integers(0, 2, (12, 16)) * 255, np.ones((8, 8))).astype(np.uint8)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (128, 96))
    assert writer.isOpened()
    for i in range(n):
        img = base if i in sharp else cv2.GaussianBlur(base, (0, 0), 3 + i % 3)
        writer.write(cv2.cvtColor(img, cv2.COLOR_GRAY2BGR))
    writer.release()


def test_sharpest_indices_by_hand() -> None:
    assert sharpest_indices([1, 5, 2, 0, 9, 3, 4], every=3) == [1, 4, 6]
    with pytest.raises(DatasetError, match="^every must be at least 1, got 0$"):
        sharpest_indices([1.0], 0)


def test_frames_from_video_keeps_the_sharp_frames(tmp_path: Path) -> None:
    video = tmp_path / "row.avi"
    write_video(video)
    samples = frames_from_video(video, "left", tmp_path / "ds", every=6, domain="field")
    # groups 0-5, 6-11 and the short 12-13: their sharp frames are 2, 9 and 13
    assert [s.path for s in samples] == [f"left/row_{i:06d}.png" for i in (2, 9, 13)]
    assert [s.time_s for s in samples] == pytest.approx([2 / 30, 9 / 30, 13 / 30])
    assert all((tmp_path / "ds" / s.path).exists() for s in samples)
    rows = read_manifest(tmp_path / "ds")
    assert [(r.label, r.source, r.domain) for r in rows] == [("left", "video", "field")] * 3
    # Appending a second video keeps the first one's rows.
    frames_from_video(video, "right", tmp_path / "ds", every=7)
    assert len(read_manifest(tmp_path / "ds")) == 5


def test_frames_from_video_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="label 'up' is not one of left, center, right"):
        frames_from_video(tmp_path / "x.avi", "up", tmp_path / "ds")
    with pytest.raises(FileNotFoundError, match="cannot open video"):
        frames_from_video(tmp_path / "missing.avi", "left", tmp_path / "ds")
