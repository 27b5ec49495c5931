"""The ``--config FILE`` and ``--set KEY=VALUE`` options every configurable command shares.

A command names the configuration sections it uses (:data:`vinenav.config.SECTIONS`); the
file may hold others, which it leaves alone. ``--set`` values are read as YAML scalars and
validated by the sections' dataclasses, like a value in the file.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from vinenav.config import ConfigError, Loaded, apply_overrides, load, parse_assignment


def add_config_options(p: argparse.ArgumentParser, uses: str) -> None:
    """``--config`` and ``--set`` on ``p``; ``uses`` says which sections the command reads."""
    p.add_argument(
        "--config",
        type=Path,
        metavar="YAML",
        help=f"vinenav YAML configuration; this command reads {uses} (other sections are allowed)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one configuration key after --config, validated like the file "
        "(e.g. control.max_angular_rad_s=2, planner.mode=depth); repeatable",
    )


def overrides_of(args: argparse.Namespace) -> list[tuple[str, Any]]:
    """The parsed ``--set`` options."""
    out = []
    for text in getattr(args, "set", None) or ():
        try:
            out.append(parse_assignment(text))
        except ConfigError as exc:
            raise ConfigError(f"--set {text}: {exc}") from exc
    return out


def load_sections(
    args: argparse.Namespace,
    sections: Iterable[str],
    extra: Iterable[tuple[str, Any]] = (),
) -> Loaded:
    """The ``sections`` from ``--config``, then ``extra`` (a command's own flags, given as
    dotted keys) and ``--set`` on top; a bad ``--set`` is named as such."""
    sets = overrides_of(args)
    loaded = load(getattr(args, "config", None), sections)
    flags = list(extra)
    if flags:
        loaded = apply_overrides(loaded, flags)
    try:
        return apply_overrides(loaded, sets) if sets else loaded
    except ConfigError as exc:
        raise ConfigError(f"--set: {exc}") from exc


def add_overwrite_option(p: argparse.ArgumentParser) -> None:
    """``--overwrite``: the one switch that lets a command replace existing outputs
    (:mod:`vinenav.io.outputs`; inputs of the command are never replaced)."""
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace outputs that already exist (never an input of this command)",
    )


def add_runtime_options(p: argparse.ArgumentParser) -> None:
    """``--provider`` and ``--threads`` for a command that loads the CNN (``planner.providers``,
    ``planner.threads``; the TensorRT cache is ``--set planner.trt_cache_dir=DIR``)."""
    p.add_argument(
        "--provider",
        action="append",
        metavar="NAME",
        help="ONNX Runtime execution provider for the CNN: cpu, cuda, tensorrt, openvino "
        "(repeat for a preference order; CPU is always last; default: the config's)",
    )
    p.add_argument("--threads", type=int, metavar="N", help="CNN inference threads")


def runtime_flags(args: argparse.Namespace) -> list[tuple[str, Any]]:
    """The ``--provider`` / ``--threads`` given, as dotted keys for :func:`load_sections`."""
    flags: list[tuple[str, Any]] = []
    if getattr(args, "provider", None):
        flags.append(("planner.providers", tuple(args.provider)))
    if getattr(args, "threads", None) is not None:
        flags.append(("planner.threads", args.threads))
    return flags


def model_files(model: str | Path | None) -> list[Path]:
    """The files a command reads for ``model`` (inputs for the output rule): a training run
    folder means its ``model.safetensors`` (so ``--out RUN/eval`` is allowed), an ``.onnx``
    file also its JSON sidecar; 'default'/'none' and unset mean nothing on disk."""
    if model is None or str(model) in ("", "default", "none", "imagenet"):
        return []
    path = Path(model)
    if path.is_dir():
        return [path / "model.safetensors"]
    if path.suffix == ".onnx":
        return [path, path.with_suffix(".json")]
    return [path]


def data_files(data: str | Path | None) -> list[Path]:
    """The data-set file a command reads as a whole (an input for the output rule): its
    ``manifest.csv``. The folder is a place, not an input: outputs may go inside it (an
    existing image there is still refused as an existing path, unless --overwrite)."""
    if data is None or str(data) == "":
        return []
    return [Path(data) / "manifest.csv"]
