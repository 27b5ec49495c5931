"""The debug image: the colour frame with the window, the centre line and the command drawn."""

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


def debug_image(rgb: np.ndarray, cmd: Command, depth_hw: tuple[int, int]) -> np.ndarray:
    """A copy of ``rgb`` with ``cmd`` drawn; the window is scaled from depth to colour pixels."""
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
