"""``vinenav bench``: speed (and accuracy) figures as JSON, one thread; ``vinenav bench
middleware``: a node's latency through ROS 2 or ROS 1.

The sections are :data:`vinenav.bench.SECTIONS`; running them is :mod:`vinenav.bench.runner`.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from vinenav.bench import SECTIONS
from vinenav.cli.main import COMMANDS
from vinenav.cli.options import add_overwrite_option
from vinenav.errors import UsageError


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    listing = "; ".join(f"{s.name}: {s.summary}" for s in SECTIONS.values())
    p = subparsers.add_parser(
        "bench",
        help=COMMANDS["bench"][1],
        description=f"Run benchmark sections on one thread and print a table. Sections: "
        f"{listing}. 'vinenav bench middleware --help' for the node latency benchmark.",
    )
    p.add_argument("--json", type=Path, metavar="OUT", help="also write the results here")
    p.add_argument("--only", metavar="SECTIONS", help="comma-separated sections (default: all)")
    p.add_argument("--quick", action="store_true", help="fewer repeats (a smoke test)")
    add_overwrite_option(p)
    p.set_defaults(func=run)
    sub = p.add_subparsers(dest="bench_command", metavar="middleware")
    m = sub.add_parser(
        "middleware",
        help="a node's latency through the middleware (frames in, commands out)",
        description="Start the node as its own process, publish synthetic depth + colour pairs "
        "at a fixed rate and measure, per pair, the time from publishing to the node's state "
        "message. ROS 2 needs ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (run inside unshare -n); "
        "ROS 1: run with the ROS 1 interpreter (.venv-ros1/bin/python -m vinenav ...).",
    )
    m.add_argument("--middleware", choices=("ros2", "ros1"), default="ros2")
    m.add_argument("--frames", type=int, default=300, help="frame pairs to send (default 300)")
    m.add_argument("--rate", type=float, default=30.0, help="pairs per second (default 30)")
    m.add_argument("--size", default="640x480", help="WIDTHxHEIGHT (default 640x480)")
    m.add_argument("--mode", default="dual", choices=("dual", "depth", "cnn"))
    m.add_argument("--model", default="none", help="'default', a path or 'none' (default none)")
    m.add_argument(
        "--out", type=Path, default=None, help="JSON file (default runs/ros/bench_MW.json)"
    )
    m.add_argument(
        "--fastdds-profile",
        type=Path,
        default=None,
        help="ROS 2: Fast DDS XML profile for the node and the driver "
        "(e.g. src/vinenav/ros/params/fastdds_large_images.xml)",
    )
    m.add_argument("--reliable", action="store_true", help="ROS 2: reliable image subscriptions")
    m.set_defaults(func=run_middleware)


def flatten(data: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    rows: list[tuple[str, Any]] = []
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            rows.extend(flatten(value, f"{name}."))
        elif isinstance(value, (str, int, float, bool)) or value is None:
            rows.append((name, value))
    return rows


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.4g}"
    return str(value)


def print_section(name: str, record: dict[str, Any]) -> None:
    rows = flatten(record)
    width = max((len(k) for k, _ in rows), default=0)
    print(f"[{name}]")
    for key, value in rows:
        print(f"  {key:<{width}}  {_fmt(value)}", flush=True)


def run(args: argparse.Namespace) -> int:
    from vinenav.bench.runner import run_sections, select
    from vinenav.io.outputs import claim_outputs, write_text

    claim_outputs([args.json], overwrite=args.overwrite)  # refused before the minutes of work
    results = run_sections(select(args.only), args.quick, on_record=print_section)
    if args.json is not None:
        text = json.dumps(results, indent=2, default=str) + "\n"
        write_text(args.json, text, overwrite=args.overwrite)
        print(f"wrote {args.json}")
    if any("error" in record for record in results["sections"].values()):
        raise UsageError("some bench sections failed (see 'error' above)")
    return 0


def run_middleware(args: argparse.Namespace) -> int:
    from vinenav.bench.middleware import MiddlewareBench, parse_size
    from vinenav.bench.middleware import run as bench_middleware

    width, height = parse_size(args.size)
    options = MiddlewareBench(
        middleware=args.middleware,
        frames=args.frames,
        rate_hz=args.rate,
        width_px=width,
        height_px=height,
        mode=args.mode,
        model=args.model,
        out=args.out,
        fastdds_profile=args.fastdds_profile,
        reliable=args.reliable,
    )
    result = bench_middleware(options)
    print(json.dumps(result, indent=2))
    print(f"wrote {options.out_path}")
    return 0
