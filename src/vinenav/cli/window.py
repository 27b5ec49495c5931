"""``vinenav window FILE...``: the depth-window detector and control law on 16-bit PNGs.

A file that cannot be read or planned on costs only its own result: its error goes to stderr
(and, with ``--json``, a ``{"file", "error"}`` line to stdout), the other files go on, and
the exit code is 1 at the end.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
from pathlib import Path

import cv2
import numpy as np

from vinenav.cli.main import COMMANDS
from vinenav.cli.options import add_config_options, add_overwrite_option, load_sections
from vinenav.core.frames import FrameError
from vinenav.core.planner import Planner
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import Command
from vinenav.errors import UsageError
from vinenav.factory import create_planner
from vinenav.io.images import ImageError, read_depth_png
from vinenav.io.outputs import atomic_output, claim_outputs
from vinenav.viz.overlay import draw_overlay, montage, write_rgb

logger = logging.getLogger(__name__)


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
    p.add_argument(
        "--json",
        action="store_true",
        help="one JSON object per file, one per line; a bad file gives {file, error}",
    )
    p.add_argument(
        "--overlay", type=Path, metavar="DIR", help="write overlay pictures here (STEM.png)"
    )
    p.add_argument(
        "--montage", type=Path, metavar="PNG", help="also write all overlays as one picture"
    )
    add_overwrite_option(p)
    p.set_defaults(func=run)


def load_settings(args: argparse.Namespace) -> VinenavConfig:
    """The planner's configuration, depth layer only (this command has no classifier)."""
    cfg: VinenavConfig = load_sections(args, ["planner"])["planner"]
    return dataclasses.replace(cfg, planner=dataclasses.replace(cfg.planner, mode="depth"))


def overlay_paths(folder: Path, files: list[Path]) -> list[Path]:
    """``folder/STEM.png`` per input; inputs with the same stem get ``STEM_2.png``, ``STEM_3.png``
    (in input order), so no overlay replaces another."""
    used: set[str] = set()
    out = []
    for path in files:
        name, n = f"{path.stem}.png", 1
        while name in used:
            n += 1
            name = f"{path.stem}_{n}.png"
        used.add(name)
        out.append(folder / name)
    return out


def _depth_and_command(path: Path, planner: Planner) -> tuple[np.ndarray, Command]:
    depth = read_depth_png(path)
    try:
        return depth, planner.plan(depth, None, stamp_s=0.0)
    except FrameError as exc:
        raise ImageError(f"{path}: {exc}") from exc


def run(args: argparse.Namespace) -> int:
    cfg = load_settings(args)
    files: list[Path] = list(args.files)
    overlays = [] if args.overlay is None else overlay_paths(args.overlay, files)
    if args.montage is not None and not cv2.haveImageWriter(str(args.montage)):
        raise UsageError(
            f"--montage {args.montage}: OpenCV cannot write this kind of picture (use .png or .jpg)"
        )
    if args.overlay is not None and args.overlay.exists() and not args.overlay.is_dir():
        raise UsageError(f"--overlay {args.overlay}: is a file, not a folder")
    # Every output is claimed before any work: an existing one is refused without --overwrite.
    claim_outputs([*overlays, args.montage], overwrite=args.overwrite, inputs=[*files, args.config])
    planner = create_planner(cfg)
    tiles: list[tuple[str, np.ndarray]] = []
    failed = 0
    for i, path in enumerate(files):
        try:
            depth, cmd = _depth_and_command(path, planner)
        except ImageError as exc:
            # One bad file costs only its own result: say why, and go on with the rest.
            failed += 1
            if args.json:
                reason = str(exc).removeprefix(f"{path}: ")
                print(json.dumps({"file": str(path), "error": reason}), flush=True)
            print(f"ERROR: {exc}", file=sys.stderr, flush=True)
            continue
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
            if overlays:
                with atomic_output(overlays[i], overwrite=args.overwrite) as temporary:
                    write_rgb(temporary, image)
            tiles.append((path.stem, image))
    if args.montage is not None and tiles:
        with atomic_output(args.montage, overwrite=args.overwrite) as temporary:
            write_rgb(temporary, montage(tiles))
    if failed:
        logger.info("%d of %d files could not be read", failed, len(files))
        return 1
    return 0
