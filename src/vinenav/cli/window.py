"""``vinenav window FILE...``: the depth-window detector and control law on 16-bit PNGs."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from vinenav.cli.main import COMMANDS
from vinenav.cli.options import add_config_options, load_sections
from vinenav.core.frames import FrameError
from vinenav.core.settings import VinenavConfig
from vinenav.errors import UsageError
from vinenav.factory import create_planner
from vinenav.io.images import ImageError, read_depth_png
from vinenav.viz.overlay import draw_overlay, montage, write_rgb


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


def load_settings(args: argparse.Namespace) -> VinenavConfig:
    """The planner's configuration, depth layer only (this command has no classifier)."""
    cfg: VinenavConfig = load_sections(args, ["planner"])["planner"]
    return dataclasses.replace(cfg, planner=dataclasses.replace(cfg.planner, mode="depth"))


def run(args: argparse.Namespace) -> int:
    cfg = load_settings(args)
    for path in args.files:  # every file is checked before any output
        if not path.is_file():
            raise UsageError(f"{path}: no such file")
    planner = create_planner(cfg)
    tiles: list[tuple[str, np.ndarray]] = []
    for path in args.files:
        try:
            depth = read_depth_png(path)
        except ImageError as exc:
            raise UsageError(str(exc)) from exc
        try:
            planner.reset()  # independent stills: no shaping or frozen-camera state between
            cmd = planner.plan(depth, None, stamp_s=0.0)
        except FrameError as exc:
            raise UsageError(f"{path}: {exc}") from exc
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
