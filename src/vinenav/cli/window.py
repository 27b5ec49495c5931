"""``vinenav window FILE...``: the depth-window detector and control law on 16-bit PNGs."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import cv2
import numpy as np

from vinenav.cli.main import COMMANDS, CliError
from vinenav.cli.options import add_config_options, load_sections
from vinenav.core.planner import FrameError
from vinenav.core.settings import VinenavConfig
from vinenav.factory import create_planner
from vinenav.viz.overlay import draw_overlay, write_rgb


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    help_text = COMMANDS["window"][1]
    p = subparsers.add_parser(
        "window",
        help=help_text,
        description=f"{help_text[0].upper()}{help_text[1:]}: obstacle stop, depth window, "
        "control law (the depth layer only; no classifier).",
    )
    p.add_argument("files", nargs="+", type=Path, metavar="FILE", help="16-bit depth PNG (mm)")
    add_config_options(p, "the planner sections")
    p.add_argument("--json", action="store_true", help="one JSON object per file, one per line")
    p.add_argument("--overlay", type=Path, metavar="DIR", help="write overlay pictures here")
    p.add_argument(
        "--montage", type=Path, metavar="PNG", help="also write all overlays as one picture"
    )
    p.set_defaults(func=run)


def read_depth_png(path: Path) -> np.ndarray:
    """An H x W uint16 depth image (mm), or a :class:`CliError` naming the file."""
    if not path.is_file():
        raise CliError(f"{path}: no such file")
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise CliError(f"{path}: not an image OpenCV can read")
    if image.dtype != np.uint16 or image.ndim != 2:
        channels = 1 if image.ndim == 2 else image.shape[2]
        raise CliError(
            f"{path}: not a 16-bit single-channel depth PNG "
            f"(got {image.dtype}, {channels} channel{'s' if channels != 1 else ''})"
        )
    return image


def load_settings(args: argparse.Namespace) -> VinenavConfig:
    """The planner's configuration, depth layer only (this command has no classifier)."""
    cfg: VinenavConfig = load_sections(args, ["planner"])["planner"]
    return dataclasses.replace(cfg, planner=dataclasses.replace(cfg.planner, mode="depth"))


def run(args: argparse.Namespace) -> int:
    cfg = load_settings(args)
    for path in args.files:  # every file is checked before any output
        if not path.is_file():
            raise CliError(f"{path}: no such file")
    planner = create_planner(cfg)
    tiles: list[tuple[str, np.ndarray]] = []
    for path in args.files:
        depth = read_depth_png(path)
        try:
            cmd = planner.plan(depth, None, stamp_s=0.0)
        except FrameError as exc:
            raise CliError(f"{path}: {exc}") from exc
        if args.json:
            record = {
                "file": str(path),
                "window": None if cmd.window is None else cmd.window.as_dict(),
                "d_px": cmd.d_px,
                "command": cmd.as_dict(),
            }
            print(json.dumps(record), flush=True)
        else:
            d = "d      -  " if cmd.d_px is None else f"d {cmd.d_px:+5.0f} px"
            print(
                f"{path}: {d}  linear {cmd.linear_m_s:.3f} m/s  angular "
                f"{cmd.angular_rad_s:+.3f} rad/s  [{cmd.source.value}: {cmd.reason}]"
            )
        if args.overlay is not None or args.montage is not None:
            image = draw_overlay(depth, cmd, cfg.camera.max_depth_mm)
            if args.overlay is not None:
                write_rgb(args.overlay / f"{path.stem}.png", image)
            tiles.append((path.stem, image))
    if args.montage is not None:
        write_rgb(args.montage, montage(tiles))
    return 0


def montage(tiles: list[tuple[str, np.ndarray]], columns: int = 4, width: int = 320) -> np.ndarray:
    """The overlays in a grid of ``columns``, each scaled to ``width`` and captioned."""
    scaled = []
    for name, image in tiles:
        h = round(image.shape[0] * width / image.shape[1])
        tile = cv2.resize(image, (width, h), interpolation=cv2.INTER_AREA)
        cv2.putText(tile, name[:40], (4, h - 24), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1)
        scaled.append(tile)
    height = max(t.shape[0] for t in scaled)
    rows = -(-len(scaled) // columns)
    grid = np.zeros((rows * height, min(columns, len(scaled)) * width, 3), np.uint8)
    for i, tile in enumerate(scaled):
        r, c = divmod(i, columns)
        grid[r * height : r * height + tile.shape[0], c * width : (c + 1) * width] = tile
    return grid
