"""``vinenav calibrate RECORDING | PNG...``: the mount the ground shows and detector thresholds.

Reads the depth frames of one recording (a bag or RealSense recording: its CameraInfo, else
the configured intrinsics, logged) or of 16-bit PNGs (the camera model chosen as in ``vinenav
window``: ``--camera`` / ``--camera-info``, else ``camera.aligned`` if the configuration sets
it, else the depth stream's). Reports the camera mount seen in the ground plane (median and
spread over the frames) and candidate ``far_ratio`` / ``min_border_ratio`` from the frames
where the configured detector finds a window (:mod:`vinenav.core.calibration`); ``--out``
writes them as a YAML file that every command takes with ``--config``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vinenav.cli.options import add_config_options, add_overwrite_option, load_sections
from vinenav.config import Loaded
from vinenav.core.calibration import Calibration
from vinenav.core.camera import Intrinsics, frame_intrinsics, scaled
from vinenav.core.frames import depth_mm
from vinenav.core.settings import VinenavConfig
from vinenav.errors import UsageError
from vinenav.io.images import ImageError, read_depth_png
from vinenav.io.outputs import claim_outputs, write_text

log = logging.getLogger(__name__)


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "calibrate",
        help="the camera mount and detector thresholds a recording or PNGs show; a YAML",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "inputs", nargs="+", type=Path, metavar="INPUT", help="one recording, or 16-bit PNGs (mm)"
    )
    camera = p.add_mutually_exclusive_group()
    camera.add_argument(
        "--camera",
        choices=("depth", "color"),
        default=None,
        help="PNGs: the configured depth or colour stream's intrinsics (as vinenav window)",
    )
    camera.add_argument(
        "--camera-info", type=Path, metavar="FILE", help="PNGs: intrinsics from this file"
    )
    add_config_options(p, "the planner sections")
    p.add_argument("--frames", type=int, default=None, help="use at most N frames")
    p.add_argument("--out", type=Path, default=None, help="write the YAML (camera.mount, detector)")
    add_overwrite_option(p)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=run)


def _png_frames(
    args: argparse.Namespace, cfg: VinenavConfig, aligned_given: bool
) -> Iterator[tuple[np.ndarray, Intrinsics]]:
    from vinenav.cli.window import _announce, camera_model

    intr, source, assumed = camera_model(args, cfg, aligned_given)
    said = False
    for path in args.inputs:
        try:
            depth = read_depth_png(path)
        except ImageError as exc:
            raise UsageError(str(exc)) from exc
        if not said:
            said = True
            _announce(intr, source, assumed, True)
        yield depth, scaled(intr, int(depth.shape[1]), int(depth.shape[0]))


def _recording_frames(path: Path, cfg: VinenavConfig) -> Iterator[tuple[np.ndarray, Intrinsics]]:
    from vinenav.io.opening import open_recording

    source = open_recording(path)  # a BagError names the file
    fallback = frame_intrinsics(cfg.camera)
    try:
        for frame in source:
            if frame.depth is None or frame.error:
                continue
            depth = depth_mm(frame.depth, cfg.camera.max_depth_mm)
            intr = frame.intrinsics or fallback
            yield depth, scaled(intr, int(depth.shape[1]), int(depth.shape[0]))
    finally:
        source.close()


def load_settings(args: argparse.Namespace) -> Loaded:
    """The planner sections (the configured mount is the fit's prior; the detector's the
    windows'), ``--set`` on top."""
    return load_sections(args, ["planner"])


def run(args: argparse.Namespace) -> int:
    loaded = load_settings(args)
    cfg: VinenavConfig = loaded["planner"]
    if args.frames is not None and args.frames <= 0:
        raise UsageError(f"--frames {args.frames} must be positive")
    for path in args.inputs:
        if not path.exists():
            raise UsageError(f"{path}: no such file")
    # The YAML is claimed before any work: an existing file (a config, even this run's
    # --config) is kept unless --overwrite, and an input is never written.
    claim_outputs([args.out], overwrite=args.overwrite, inputs=[*args.inputs, args.config])
    pngs = all(p.suffix.lower() == ".png" for p in args.inputs)
    if not pngs and len(args.inputs) != 1:
        raise UsageError("give one recording, or any number of 16-bit depth PNGs")
    if not pngs and (args.camera is not None or args.camera_info is not None):
        raise UsageError("--camera / --camera-info are for PNGs; a recording brings its own")
    frames = (
        _png_frames(args, cfg, loaded.gives("camera.aligned"))
        if pngs
        else _recording_frames(args.inputs[0], cfg)
    )
    # Every frame is fitted (not every n-th, as while driving).
    estimate = dataclasses.replace(cfg.camera.mount_estimate, every_n_frames=1)
    calib = Calibration(cfg.camera.mount, estimate, cfg.detector, cfg.camera.max_depth_mm)
    for depth, intr in frames:
        calib.add(depth, intr)
        if args.frames is not None and calib.frames >= args.frames:
            break
    if calib.frames == 0:
        raise UsageError("no depth frames to calibrate on")
    summary = calib.summary()
    values = calib.yaml_values()
    if args.out is not None:
        _write_yaml(args.out, values, args, calib.frames)
    if args.json:
        print(json.dumps({"inputs": [str(p) for p in args.inputs], **summary, "yaml": values}))
    else:
        _print_report(summary)
        if args.out is not None:
            print(f"wrote {args.out}")
    return 0


def _write_yaml(path: Path, values: dict[str, Any], args: argparse.Namespace, frames: int) -> None:
    inputs: list[Path] = args.inputs
    names = ", ".join(str(p) for p in inputs[:3]) + (" ..." if len(inputs) > 3 else "")
    head = f"# vinenav calibrate: {frames} frames of {names}\n"
    if "camera" not in values:
        head += "# no ground-plane fit was accepted: camera.mount not set\n"
    if "detector" not in values:
        head += "# the detector found no window: detector thresholds not set\n"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        text = head + yaml.safe_dump(values, sort_keys=False)
        write_text(path, text, overwrite=args.overwrite, inputs=[*inputs, args.config])
    except OSError as exc:
        raise UsageError(f"{path}: cannot write ({exc.strerror or exc})") from exc


def _print_report(summary: dict[str, Any]) -> None:
    print(f"{summary['frames']} frames; ground fits {summary['ground_fits']}")
    for why, n in summary["ground_refused"].items():
        print(f"  refused {n}: {why}")
    mount = summary["mount"]
    if mount is None:
        print("mount: no ground-plane fit accepted")
    else:
        for name, s in mount.items():
            print(
                f"mount {name}: median {s['median']:.3f}, spread (IQR) {s['iqr']:.3f}, "
                f"range {s['min']:.3f} .. {s['max']:.3f}"
            )
    t = summary["thresholds"]
    if t is None:
        print(f"windows {summary['windows']}: no thresholds")
    else:
        print(
            f"windows {summary['windows']}: row end {t['row_end_ratio_median']:.3f}, canopy "
            f"{t['canopy_ratio_median']:.3f} of the maximum depth (separation "
            f"{t['separation']:.3f}); far_ratio {t['far_ratio']}, min_border_ratio "
            f"{t['min_border_ratio']}"
        )
