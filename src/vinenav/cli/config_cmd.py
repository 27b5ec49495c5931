"""``vinenav config [--config FILE]``: the resolved configuration as YAML."""

from __future__ import annotations

import argparse
from pathlib import Path

from vinenav.cli.main import COMMANDS
from vinenav.config import dump_yaml
from vinenav.core.settings import load_config


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "config",
        help=COMMANDS["config"][1],
        description="Print the defaults, overridden by --config, as YAML (a valid config file).",
    )
    p.add_argument("--config", type=Path, help="YAML file to validate and resolve")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    print(dump_yaml(load_config(args.config), comments=True), end="")
    return 0
