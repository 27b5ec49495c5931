"""The ``vinenav`` command line.

Each subcommand lives in its own module under :mod:`vinenav.cli` and exposes
``register(subparsers)``; its ``run`` is bound through ``set_defaults(func=...)``.
Modules are imported only for the command being run (and for ``--help``), so
``vinenav window`` never pays for torch or MuJoCo.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
import traceback
from collections.abc import Sequence
from typing import Any

from vinenav.errors import UsageError, VinenavError

# command name -> (module, one-line help). A module that is absent (or whose
# optional dependencies are missing) leaves the command out with a clear message.
COMMANDS: dict[str, tuple[str, str]] = {
    "window": ("vinenav.cli.window", "find the row-end window in depth PNGs; compute commands"),
    "calibrate": (
        "vinenav.cli.calibrate",
        "the camera mount and detector thresholds a recording or PNGs show; a YAML",
    ),
    "config": ("vinenav.cli.config_cmd", "print the resolved configuration as YAML"),
    "bench": ("vinenav.cli.bench", "benchmark the planner pipeline on one thread"),
    "samples": ("vinenav.cli.samples", "write the synthetic sample frames (depth + colour PNGs)"),
    "sim": ("vinenav.cli.sim", "closed-loop evaluation in the MuJoCo vineyard simulator"),
    "dataset": ("vinenav.cli.dataset", "build labelled image data sets (from video or simulator)"),
    "train": ("vinenav.cli.train", "train or fine-tune the CNN backup"),
    "evaluate": ("vinenav.cli.evaluate", "evaluate a model: Table 2, confusion matrix"),
    "compare": ("vinenav.cli.compare", "compare architectures: parameters, GFLOPs, accuracy"),
    "explain": ("vinenav.cli.explain", "Grad-CAM and feature maps of a model"),
    "export": ("vinenav.cli.export", "export a checkpoint to ONNX (fp32/fp16/int8, pruned)"),
    "replay": ("vinenav.cli.replay", "run the planner over a recorded bag or RealSense recording"),
    "run": ("vinenav.cli.run", "run the planner live on a RealSense, a recording or the simulator"),
    "autolabel": ("vinenav.cli.autolabel", "label simulator frames from the depth layer"),
    "experiment": (
        "vinenav.cli.experiment",
        "experiments: the field-learning summary, the freeze-depth sweep",
    ),
}


#: Exit code of a user error (a :class:`~vinenav.errors.VinenavError`, a file problem).
USER_ERROR = 1
#: Exit code of a bug: an exception vinenav did not raise on purpose.
BUG = 3


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vinenav", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=_version())
    parser.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=0,
        help="log INFO messages (-vv: DEBUG) and print the traceback of an error",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        if only is not None and name != only:
            # Cheap placeholder so the usage line still lists every command.
            sub.add_parser(name, help=help_text, add_help=False)
            continue
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name is not None and module_name.startswith(exc.name):
                continue  # command not implemented in this build
            missing = exc.name
            p = sub.add_parser(name, help=f"{help_text} (unavailable: {missing} missing)")
            p.set_defaults(func=_missing(name, str(missing)))
            continue
        module.register(sub)
    return parser


def _missing(name: str, missing: str):  # type: ignore[no-untyped-def]
    def run(_args: argparse.Namespace) -> int:
        raise UsageError(
            f"'vinenav {name}' needs the Python package '{missing}', which is not installed "
            "(install vinenav with its extras: pip install -e '.[train,sim,io]')"
        )

    return run


def _version() -> str:
    from vinenav import __version__

    return f"vinenav {__version__}"


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    first = next((a for a in argv if not a.startswith("-")), None)
    only = first if first in COMMANDS else None
    parser = build_parser(only)
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    verbose = int(getattr(args, "verbose", 0) or 0)
    _configure_logging(verbose)
    try:
        result = args.func(args)
    except KeyboardInterrupt:
        print("ERROR: interrupted", file=sys.stderr)
        return 130
    except (VinenavError, OSError) as exc:
        # A user error: bad input, a bad setting, a missing file or device. One line.
        if verbose:
            traceback.print_exc()
        print(f"ERROR: {exc}", file=sys.stderr)
        return USER_ERROR
    except Exception as exc:  # noqa: BLE001 - anything else is a bug; say so in one line
        if verbose:
            traceback.print_exc()
        hint = "" if verbose else " (run with -v for the traceback)"
        print(f"ERROR: bug in vinenav: {type(exc).__name__}: {exc}{hint}", file=sys.stderr)
        return BUG
    return int(result or 0)


class _CliHandler(logging.StreamHandler):  # type: ignore[type-arg]
    """The handler main() installs (a second main() replaces it); writes to whatever
    ``sys.stderr`` is at the time, so a replaced stderr (tests, pipes) is honoured."""

    @property  # type: ignore[override]
    def stream(self) -> Any:
        return sys.stderr

    @stream.setter
    def stream(self, _value: Any) -> None:
        pass


def _configure_logging(verbose: int) -> None:
    """vinenav's loggers to stderr: WARNING by default, INFO with ``-v``, DEBUG with ``-vv``.

    Only the ``vinenav`` logger is configured (not the root), so third-party libraries stay
    quiet and records still propagate to whatever the host (e.g. pytest) has installed.
    """
    log = logging.getLogger("vinenav")
    for old in [h for h in log.handlers if isinstance(h, _CliHandler)]:
        log.removeHandler(old)
    handler = _CliHandler()
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    log.addHandler(handler)
    log.setLevel(
        logging.WARNING if verbose <= 0 else logging.INFO if verbose == 1 else logging.DEBUG
    )


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
