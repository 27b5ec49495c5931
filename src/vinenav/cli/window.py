"""``vinenav window FILE...``: the depth-window detector and control law on 16-bit PNGs.

A PNG carries no intrinsics, so the camera model is always chosen and said: ``--camera
depth|color`` (the configured ``camera.depth`` / ``camera.color``), or ``--camera-info FILE``
(:mod:`vinenav.io.camera_info`); without either, ``camera.aligned`` decides when the
configuration sets it, else the depth stream's (a 16-bit depth PNG is a depth-stream image
unless it was saved from aligned depth), with a warning. The intrinsics are scaled to each
PNG's size; every record names them (``"camera"``) and the mount used (``"mount"``).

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
from vinenav.config import Loaded
from vinenav.core.camera import Intrinsics, scaled
from vinenav.core.frames import FrameError
from vinenav.core.planner import Planner, window_record
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import Command
from vinenav.errors import UsageError
from vinenav.factory import create_planner
from vinenav.io.camera_info import as_record, read_camera_info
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
    camera = p.add_mutually_exclusive_group()
    camera.add_argument(
        "--camera",
        choices=("depth", "color"),
        default=None,
        help="the PNGs' intrinsics: the configured depth stream (camera.depth) or colour "
        "stream (camera.color, for depth aligned to colour); scaled to each PNG's size "
        "(default: camera.aligned if the configuration sets it, else depth, with a warning)",
    )
    camera.add_argument(
        "--camera-info",
        type=Path,
        metavar="FILE",
        help="the PNGs' intrinsics from a camera_info YAML (ROS camera_calibration_parsers) "
        "or JSON (sensor_msgs/CameraInfo, RealSense intrinsics)",
    )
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
    return _depth_only(load_sections(args, ["planner"]))


def _depth_only(loaded: Loaded) -> VinenavConfig:
    cfg: VinenavConfig = loaded["planner"]
    return dataclasses.replace(cfg, planner=dataclasses.replace(cfg.planner, mode="depth"))


def camera_model(
    args: argparse.Namespace, cfg: VinenavConfig, aligned_given: bool
) -> tuple[Intrinsics, str, bool]:
    """(intrinsics, source, assumed): what the PNGs are read with, and whether nobody said."""
    if args.camera_info is not None:
        return read_camera_info(args.camera_info), str(args.camera_info), False
    if args.camera is not None:
        return getattr(cfg.camera, args.camera), args.camera, False
    if aligned_given:
        which = "color" if cfg.camera.aligned else "depth"
        return getattr(cfg.camera, which), which, False
    return cfg.camera.depth, "depth", True


def _announce(intr: Intrinsics, source: str, assumed: bool, as_json: bool) -> None:
    """Say which camera model the PNGs are read with (a warning when nobody chose it)."""
    numbers = (
        f"fx {intr.fx:.2f} fy {intr.fy:.2f} cx {intr.cx:.2f} cy {intr.cy:.2f} "
        f"at {intr.width}x{intr.height}"
    )
    if assumed:
        logging.getLogger(__name__).warning(
            "no --camera or --camera-info: the PNGs are read with the DEPTH stream's "
            "intrinsics (camera.depth: %s); depth aligned to colour needs --camera color",
            numbers,
        )
    if not as_json:
        label = f"{source} (assumed)" if assumed else source
        print(f"camera: {label}: {numbers} (scaled to each PNG's size)")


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


def _depth_and_command(
    path: Path, planner: Planner, intr: Intrinsics
) -> tuple[np.ndarray, Intrinsics, Command]:
    """The PNG, the intrinsics scaled to its size, and the planner's command on it alone."""
    depth = read_depth_png(path)
    frame = scaled(intr, int(depth.shape[1]), int(depth.shape[0]))
    try:
        return depth, frame, planner.plan_still(depth, frame)
    except FrameError as exc:
        raise ImageError(f"{path}: {exc}") from exc


def run(args: argparse.Namespace) -> int:
    loaded = load_sections(args, ["planner"])
    cfg = _depth_only(loaded)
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
    intr, source, assumed = camera_model(args, cfg, loaded.gives("camera.aligned"))
    planner = create_planner(cfg)
    tiles: list[tuple[str, np.ndarray]] = []
    failed = 0
    said = False
    for i, path in enumerate(files):
        try:
            depth, frame, cmd = _depth_and_command(path, planner, intr)
        except ImageError as exc:
            # One bad file costs only its own result: say why, and go on with the rest.
            failed += 1
            if args.json:
                reason = str(exc).removeprefix(f"{path}: ")
                print(json.dumps({"file": str(path), "error": reason}), flush=True)
            print(f"ERROR: {exc}", file=sys.stderr, flush=True)
            continue
        if not said:  # once a PNG is read: a run of bad files stays one error line each
            said = True
            _announce(intr, source, assumed, args.json)
        if args.json:
            camera = as_record(frame, source)
            if assumed:
                camera["assumed"] = True  # nobody said: see the warning
            record = {
                **window_record(str(path), cmd),
                "camera": camera,
                "mount": None if cmd.mount is None else cmd.mount.as_dict(),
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
