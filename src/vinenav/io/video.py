"""An overlay video of a run: the colour frame with the window, the command and its reason."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from vinenav.core.types import Command


def draw_overlay(rgb: np.ndarray, depth: np.ndarray | None, cmd: Command) -> np.ndarray:
    """The frame (RGB) with the planner's decision drawn on it (vinenav.viz.overlay if present)."""
    try:
        from vinenav.viz.overlay import draw_overlay as core_overlay
    except ImportError:  # the core's drawing is optional; fall back to a plain one
        core_overlay = None  # type: ignore[assignment]
    if core_overlay is not None and depth is not None:
        return np.asarray(core_overlay(depth, cmd, rgb=rgb))
    img = np.ascontiguousarray(rgb).copy()
    h, w = img.shape[:2]
    cv2.line(img, (w // 2, 0), (w // 2, h - 1), (255, 255, 255), 1)
    if cmd.window is not None:
        win = cmd.window
        cv2.rectangle(img, (win.x, win.y), (win.x + win.w - 1, win.y + win.h - 1), (255, 0, 0), 2)
    scale = max(0.3, w / 1280)
    text = f"{cmd.source.value} v={cmd.linear_m_s:+.2f} w={cmd.angular_rad_s:+.2f}"
    cv2.putText(
        img, text, (4, int(18 * scale * 2)), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 0), 1
    )
    cv2.putText(
        img, cmd.reason[:60], (4, h - 6), cv2.FONT_HERSHEY_SIMPLEX, scale * 0.8, (255, 255, 0), 1
    )
    return img


class OverlayVideo:
    """Writes an MP4 (OpenCV's mp4v encoder, no ffmpeg needed); frames may differ in size."""

    def __init__(self, path: str | Path, fps: float = 15.0) -> None:
        self.path = Path(path)
        self.fps = fps
        self._writer: cv2.VideoWriter | None = None
        self._size: tuple[int, int] | None = None
        self.frames = 0

    def add(self, rgb: np.ndarray | None, depth: np.ndarray | None, cmd: Command) -> None:
        if rgb is None:
            if self._size is None:
                return  # nothing to show yet
            rgb = np.zeros((self._size[1], self._size[0], 3), np.uint8)  # a black frame: no image
        img = draw_overlay(rgb, depth, cmd)
        if self._writer is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._size = (img.shape[1], img.shape[0])
            fourcc = cv2.VideoWriter_fourcc(*"mp4v")  # type: ignore[attr-defined]
            self._writer = cv2.VideoWriter(str(self.path), fourcc, self.fps, self._size)
            if not self._writer.isOpened():
                raise OSError(f"{self.path}: cannot open a video writer")
        if (img.shape[1], img.shape[0]) != self._size:
            img = cv2.resize(img, self._size)
        self._writer.write(np.ascontiguousarray(img[:, :, ::-1]))
        self.frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None
