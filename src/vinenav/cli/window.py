"""``vinenav window FILE...``: the depth-window detector and control law on 16-bit PNGs.

A PNG carries no intrinsics, so the camera model is always chosen and said: ``--camera
depth|color`` (the configured ``camera.depth`` / ``camera.color``), or ``--camera-info FILE``
(:mod:`vinenav.io.camera_info`); without either, ``camera.aligned`` decides when the
configuration sets it, else the depth stream's (a 16-bit depth PNG is a depth-stream image
unless it was saved from aligned depth), with a warning. The intrinsics are scaled to each
PNG's size; every record names them (``"camera"``) and the mount used (``"mount"``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
from pathlib import Path

import numpy as np

from vinenav.cli.main import COMMANDS
from vinenav.cli.options import add_config_options, load_sections
from vinenav.config import Loaded
from vinenav.core.camera import Intrinsics, scaled
from vinenav.core.frames import FrameError
from vinenav.core.settings import VinenavConfig
from vinenav.errors import UsageError
from vinenav.factory import create_planner
from vinenav.io.camera_info import as_record, read_camera_info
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
    p.add_argument("--json", action="store_true", help="one JSON object per file, one per line")
    p.add_argument("--overlay", type=Path, metavar="DIR", help="write overlay pictures here")
    p.add_argument(
        "--montage", type=Path, metavar="PNG", help="also write all overlays as one picture"
    )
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


def run(args: argparse.Namespace) -> int:
    loaded = load_sections(args, ["planner"])
    cfg = _depth_only(loaded)
    for path in args.files:  # every file is checked before any output
        if not path.is_file():
            raise UsageError(f"{path}: no such file")
    intr, source, assumed = camera_model(args, cfg, loaded.gives("camera.aligned"))
    planner = create_planner(cfg)
    tiles: list[tuple[str, np.ndarray]] = []
    said = False
    for path in args.files:
        try:
            depth = read_depth_png(path)
        except ImageError as exc:
            raise UsageError(str(exc)) from exc
        if not said:  # once a PNG is read: a bad file stays a one-line error
            said = True
            _announce(intr, source, assumed, args.json)
        frame = scaled(intr, int(depth.shape[1]), int(depth.shape[0]))
        planner.reset()  # each file on its own: its result does not depend on the others
        try:
            planner.reset()  # independent stills: no shaping, frozen-camera or mount state between
            cmd = planner.plan(depth, None, stamp_s=0.0, intrinsics=frame)
        except FrameError as exc:
            raise UsageError(f"{path}: {exc}") from exc
        if args.json:
            camera = as_record(frame, source)
            if assumed:
                camera["assumed"] = True  # nobody said: see the warning
            record = {
                "file": str(path),
                "window": None if cmd.window is None else cmd.window.as_dict(),
                "d_px": cmd.d_px,
                "command": cmd.as_dict(),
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
            if args.overlay is not None:
                write_rgb(args.overlay / f"{path.stem}.png", image)
            tiles.append((path.stem, image))
    if args.montage is not None:
        write_rgb(args.montage, montage(tiles))
    return 0
