"""The debug image: the colour frame with the window, the centre line and the command drawn.

Drawn by :func:`vinenav.viz.overlay.draw_overlay` (the same picture as ``vinenav window
--overlay``) when the core has it, else by the small fallback here.
"""

from __future__ import annotations

import cv2
import numpy as np

from vinenav.core.types import Command

_SOURCE_COLOUR = {  # RGB
    "depth": (0, 220, 0),
    "cnn": (0, 160, 255),
    "obstacle": (255, 0, 0),
    "stop": (255, 160, 0),
}


def debug_image(
    rgb: np.ndarray, cmd: Command, depth_mm: np.ndarray, max_depth_mm: int = 8000
) -> np.ndarray:
    """``cmd`` drawn on a copy of ``rgb`` (on the colourised depth if their sizes differ)."""
    try:
        from vinenav.viz.overlay import draw_overlay
    except ImportError:
        return _fallback(rgb, cmd, depth_mm.shape[:2])
    same = rgb.shape[:2] == depth_mm.shape[:2]
    return draw_overlay(depth_mm, cmd, max_depth_mm, rgb=rgb if same else None)


def _fallback(rgb: np.ndarray, cmd: Command, depth_hw: tuple[int, ...]) -> np.ndarray:
    out = np.ascontiguousarray(rgb).copy()
    h, w = out.shape[:2]
    colour = _SOURCE_COLOUR.get(cmd.source.value, (255, 255, 255))
    cv2.line(out, (w // 2, 0), (w // 2, h - 1), (255, 255, 255), 1)
    win = cmd.window
    if win is not None:
        sy, sx = h / depth_hw[0], w / depth_hw[1]
        p0 = (int(win.x * sx), int(win.y * sy))
        p1 = (int((win.x + win.w) * sx) - 1, int((win.y + win.h) * sy) - 1)
        cv2.rectangle(out, p0, p1, colour, 2)
        cx = int(win.center_x * sx)
        cv2.line(out, (cx, 0), (cx, h - 1), colour, 1)
    scale = max(0.3, h / 960)
    text = f"{cmd.source.value} v={cmd.linear_m_s:+.2f} w={cmd.angular_rad_s:+.2f}"
    cv2.putText(out, text, (4, int(18 * scale * 2)), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1)
    if cmd.is_stop:
        cv2.putText(
            out, cmd.reason[:60], (4, h - 6), cv2.FONT_HERSHEY_SIMPLEX, scale * 0.8, colour, 1
        )
    return out
