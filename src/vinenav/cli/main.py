"""The ``vinenav`` command line.

Each subcommand lives in its own module under :mod:`vinenav.cli` and exposes
``register(subparsers)``; its ``run`` is bound through ``set_defaults(func=...)``.
Modules are imported only for the command being run (and for ``--help``), so
``vinenav window`` never pays for torch or MuJoCo.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

# command name -> (module, one-line help). A module that is absent (or whose
# optional dependencies are missing) leaves the command out with a clear message.
COMMANDS: dict[str, tuple[str, str]] = {
    "window": ("vinenav.cli.window", "find the row-end window in depth PNGs; compute commands"),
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
    "experiment": ("vinenav.cli.experiment", "experiments: the field-learning summary"),
}


class CliError(Exception):
    """An error to print as one ``ERROR:`` line, with a non-zero exit code."""


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vinenav", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=_version())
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
        raise CliError(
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
    try:
        result = args.func(args)
    except CliError as exc:
        print(f"ERROR: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("ERROR: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the CLI promises one line, no traceback
        from vinenav.config import ConfigError

        if isinstance(exc, (ConfigError, FileNotFoundError, ValueError, OSError)):
            print(f"ERROR: {exc}", file=sys.stderr)
            return 1
        print(f"ERROR: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    return int(result or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
