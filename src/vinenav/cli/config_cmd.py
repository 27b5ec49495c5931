"""``vinenav config [--config FILE]``: the resolved configuration as YAML."""

from __future__ import annotations

import argparse

from vinenav.cli.main import COMMANDS
from vinenav.cli.options import add_config_options, load_sections
from vinenav.config import SECTIONS, Loaded, dump_yaml, sections_in


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "config",
        help=COMMANDS["config"][1],
        description="Print the defaults, overridden by --config and --set, as YAML (a valid "
        "config file): the planner sections, and every other section the file holds.",
    )
    add_config_options(p, "every section it holds (and prints the planner's)")
    p.set_defaults(func=run)


def load_settings(args: argparse.Namespace) -> Loaded:
    """The planner sections and every other section the file (or a --set) names."""
    names = ["planner", *sections_in(args.config)]
    names += [key.partition(".")[0] for key in args.set if key.partition(".")[0] in SECTIONS]
    return load_sections(args, dict.fromkeys(names))


def run(args: argparse.Namespace) -> int:
    loaded = load_settings(args)
    print(dump_yaml(loaded["planner"], comments=True), end="")
    for name, cfg in loaded.sections.items():
        if name != "planner":
            body = dump_yaml(cfg, comments=True)
            print(f"{name}:\n" + "".join(f"  {line}\n" for line in body.splitlines()), end="")
    return 0
