"""Debug pictures like the paper's field figures: the window, d and the command on the depth.

Used by ``vinenav window --overlay``/``--montage``, the simulator's report and the ROS debug
image (:func:`debug_image`).
All images are RGB (not OpenCV's BGR); write them with :func:`write_rgb`.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from vinenav.core.types import Command, Source

RED = (230, 30, 30)
WHITE = (255, 255, 255)
YELLOW = (255, 220, 0)
SOURCE_COLOURS = {
    Source.DEPTH: (40, 220, 40),
    Source.CNN: (0, 200, 255),
    Source.OBSTACLE: RED,
    Source.STOP: RED,
    Source.ODOMETRY: (255, 160, 0),
}


def colorize_depth(depth_mm: np.ndarray, max_depth_mm: int = 8000) -> np.ndarray:
    """H x W x 3 RGB: near blue to far red (turbo colour map), invalid pixels black."""
    scaled = np.clip(depth_mm.astype(np.float32) * (255.0 / max_depth_mm), 0, 255).astype(np.uint8)
    bgr = cv2.applyColorMap(scaled, cv2.COLORMAP_TURBO)
    bgr[(depth_mm == 0) | (depth_mm > max_depth_mm)] = 0
    return np.ascontiguousarray(bgr[:, :, ::-1])


def draw_overlay(
    depth_mm: np.ndarray,
    command: Command,
    max_depth_mm: int = 8000,
    rgb: np.ndarray | None = None,
) -> np.ndarray:
    """The window (red), d, the frame centre and the command arrow over the colourised depth
    (or over ``rgb`` when given). The arrow turns left for angular > 0 (REP 103)."""
    image = colorize_depth(depth_mm, max_depth_mm) if rgb is None else rgb.copy()
    height, width = image.shape[:2]
    scale = max(0.35, width / 1280.0)
    thick = max(1, round(width / 320))
    xc = width // 2
    for y in range(0, height, 12):  # dashed centre line: X_c
        cv2.line(image, (xc, y), (xc, min(y + 6, height - 1)), WHITE, 1)
    win = command.window
    if win is not None:
        cv2.rectangle(image, (win.x, win.y), (win.x + win.w - 1, win.y + win.h - 1), RED, thick)
        xw = int(round(win.center_x))
        ymid = win.y + win.h // 2
        cv2.line(image, (xw, win.y), (xw, win.y + win.h - 1), RED, thick)
        cv2.arrowedLine(image, (xc, ymid), (xw, ymid), YELLOW, thick, tipLength=0.2)
        _text(image, f"d = {win.d_px:+.0f} px", (min(xw, xc), max(12, win.y - 6)), scale, YELLOW)
    _arrow(image, command, thick)
    colour = SOURCE_COLOURS[command.source]
    label = f"{command.source.value}: {command.reason}"
    _text(image, label[:60], (6, int(22 * scale / 0.5)), scale, colour)
    speeds = f"v {command.linear_m_s:.2f} m/s  w {command.angular_rad_s:+.2f} rad/s"
    _text(image, speeds, (6, height - 8), scale, colour)
    return image


def debug_image(
    rgb: np.ndarray, command: Command, depth_mm: np.ndarray, max_depth_mm: int = 8000
) -> np.ndarray:
    """The ROS debug picture: :func:`draw_overlay` on a copy of ``rgb``, or on the colourised
    depth when the two differ in size (the window is in depth pixels)."""
    same = rgb.shape[:2] == depth_mm.shape[:2]
    return draw_overlay(depth_mm, command, max_depth_mm, rgb=rgb if same else None)


def montage(tiles: list[tuple[str, np.ndarray]], columns: int = 4, width: int = 320) -> np.ndarray:
    """The pictures in a grid of ``columns``, each scaled to ``width`` and captioned."""
    if not tiles:
        raise ValueError("a montage needs at least one picture")
    scaled = []
    for name, image in tiles:
        h = round(image.shape[0] * width / image.shape[1])
        tile = cv2.resize(image, (width, h), interpolation=cv2.INTER_AREA)
        cv2.putText(tile, name[:40], (4, h - 24), cv2.FONT_HERSHEY_SIMPLEX, 0.4, WHITE, 1)
        scaled.append(tile)
    height = max(t.shape[0] for t in scaled)
    rows = -(-len(scaled) // columns)
    grid = np.zeros((rows * height, min(columns, len(scaled)) * width, 3), np.uint8)
    for i, tile in enumerate(scaled):
        r, c = divmod(i, columns)
        grid[r * height : r * height + tile.shape[0], c * width : (c + 1) * width] = tile
    return grid


def _arrow(image: np.ndarray, command: Command, thick: int) -> None:
    height, width = image.shape[:2]
    base = (width // 2, height - int(0.12 * height))
    colour = SOURCE_COLOURS[command.source]
    if command.is_stop:
        cv2.circle(image, base, int(0.05 * height), colour, thick)
        return
    # Length from the linear speed (1 m/s = 30 % of the height), heading from the angular
    # speed: positive (left turn) tilts the arrow to the left.
    length = 0.3 * height * max(0.15, min(1.0, abs(command.linear_m_s)))
    theta = max(-1.2, min(1.2, 0.6 * command.angular_rad_s))
    tip = (int(base[0] - length * math.sin(theta)), int(base[1] - length * math.cos(theta)))
    cv2.arrowedLine(image, base, tip, colour, thick + 1, tipLength=0.25)


def _text(
    image: np.ndarray, text: str, org: tuple[int, int], scale: float, colour: tuple[int, int, int]
) -> None:
    cv2.putText(image, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(image, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)


def write_rgb(path: str | Path, image: np.ndarray) -> Path:
    """Write an RGB image (PNG/JPEG by extension); the parent folder is created."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    params = [cv2.IMWRITE_JPEG_QUALITY, 80] if path.suffix.lower() in (".jpg", ".jpeg") else []
    if not cv2.imwrite(str(path), np.ascontiguousarray(image[:, :, ::-1]), params):
        raise OSError(f"{path}: could not write the image")
    return path
