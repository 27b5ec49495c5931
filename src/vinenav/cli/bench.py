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
from vinenav.config import flatten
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
    sub = p.add_subparsers(dest="bench_command", metavar="middleware|geometry|soak")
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
    add_overwrite_option(m)
    m.set_defaults(func=run_middleware)
    g = sub.add_parser(
        "geometry",
        help="the geometry benchmark's scenes as files, or score 'vinenav window' on them",
        description="Independent ray-cast corridor scenes (vinenav.bench.corridor). --write DIR: "
        "the scenes as 16-bit depth PNGs (mm, the D435i depth intrinsics) and DIR/truth.json; "
        "then 'vinenav window --set camera.aligned=false DIR/*.png --json > W.jsonl' and "
        "'vinenav bench geometry --score DIR/truth.json W.jsonl' give the section's figures. "
        "With neither, run the section with these scenes.",
    )
    g.add_argument("--scenes", type=int, default=None, help="number of scenes (default 300)")
    g.add_argument("--seed", type=int, default=None, help="scene seed (default 13)")
    g.add_argument("--write", type=Path, metavar="DIR", help="write the PNGs and truth.json here")
    g.add_argument(
        "--score",
        nargs=2,
        type=Path,
        metavar=("TRUTH", "JSONL"),
        help="score 'vinenav window --json' lines against a truth.json",
    )
    g.add_argument(
        "--stop-distance",
        type=float,
        default=0.8,
        help="--score: obstacles nearer than this (m) must be stopped for (default 0.8, the "
        "default obstacle.near_mm)",
    )
    g.add_argument("--quick", action="store_true", help="24 scenes (a smoke test)")
    g.add_argument(
        "--json", dest="geometry_json", type=Path, metavar="OUT", help="also write the figures"
    )
    add_overwrite_option(g)
    g.set_defaults(func=run_geometry)
    s = sub.add_parser(
        "soak",
        help="simulated hours of driving with faults injected: RSS, latency, time to a stop",
        description="The nodes' session (decode, pairing, watchdog, frozen-camera check, "
        "planner, model loading; no middleware) on a simulated clock at the frame rate, with "
        "synthetic 640x480 frames and the bundled INT8 model; faults (camera stops, dropped "
        "colour bursts, out-of-order stamps, wrong encodings, a frozen camera, the model file "
        "removed or corrupted) on a schedule. Reports RSS over time, command latency "
        "percentiles and every fault's time to a stop (vinenav.bench.soak). The simulated "
        "time runs as fast as the machine plans (the wall time is reported).",
    )
    s.add_argument("--duration-s", type=float, default=60.0, help="simulated seconds (default 60)")
    s.add_argument("--rate-hz", type=float, default=10.0, help="frame pairs per second (10)")
    s.add_argument(
        "--fault-every-s",
        type=float,
        default=None,
        help="simulated seconds between faults (default: each kind at least twice, 4..30 s)",
    )
    s.add_argument("--size", default="640x480", help="WIDTHxHEIGHT (default 640x480)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--json", dest="soak_json", type=Path, metavar="OUT", help="write the record")
    s.add_argument(
        "--plot", type=Path, metavar="DIR", help="write soak_rss.png and soak_latency.png here"
    )
    add_overwrite_option(s)
    s.set_defaults(func=run_soak)


def table_rows(record: dict[str, Any]) -> list[tuple[str, Any]]:
    """A section's record as (dotted name, scalar) rows: lists are left out of the table."""
    scalar = (str, int, float, bool, type(None))
    return [(k, v) for k, v in flatten(record).items() if isinstance(v, scalar)]


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.4g}"
    return str(value)


def print_section(name: str, record: dict[str, Any]) -> None:
    rows = table_rows(record)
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
    from vinenav.io.outputs import claim_outputs

    # The JSON and its histogram are claimed before the node starts (kept unless --overwrite).
    out = options.out_path
    claim_outputs([out, out.with_suffix(".png")], overwrite=bool(getattr(args, "overwrite", False)))
    result = bench_middleware(options)
    print(json.dumps(result, indent=2))
    print(f"wrote {options.out_path}")
    return 0


def run_geometry(args: argparse.Namespace) -> int:
    from vinenav.bench import geometry

    n = geometry.DEFAULT_SCENES if args.scenes is None else args.scenes
    seed = geometry.DEFAULT_SEED if args.seed is None else args.seed
    if n < 1:
        raise UsageError(f"--scenes {n}: must be at least 1")
    if args.write is not None and args.score is not None:
        raise UsageError("--write and --score are separate steps: give one")
    from vinenav.io.outputs import claim_outputs, write_text

    overwrite = bool(getattr(args, "overwrite", False))
    if args.write is not None:
        written = [args.write / geometry.frame_name(i) for i in range(n)]
        claim_outputs([*written, args.write / "truth.json"], overwrite=overwrite)
        paths, truth = geometry.write_scenes(args.write, n, seed)
        print(f"wrote {len(paths)} depth PNGs and {truth}")
        print(
            f"next: vinenav window --camera depth {args.write}/geometry_*.png "
            f"--json > W.jsonl && vinenav bench geometry --score {truth} W.jsonl"
        )
        return 0
    claim_outputs([args.geometry_json], overwrite=overwrite)  # before the minutes of work
    if args.score is not None:
        truth_path, lines_path = args.score
        for path in (truth_path, lines_path):
            if not path.is_file():
                raise UsageError(f"{path}: no such file")
        try:
            record = geometry.score_files(
                truth_path, lines_path.read_text(encoding="utf-8").splitlines(), args.stop_distance
            )
        except (ValueError, KeyError) as exc:
            raise UsageError(f"--score: {exc}") from exc
    else:
        record = geometry.bench_geometry(n, seed, quick=args.quick)
    print_section("geometry", record)
    if args.geometry_json is not None:
        args.geometry_json.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps(record, indent=2, default=str) + "\n"
        write_text(args.geometry_json, text, overwrite=overwrite)
        print(f"wrote {args.geometry_json}")
    return 0


def run_soak(args: argparse.Namespace) -> int:
    from vinenav.bench.middleware import parse_size
    from vinenav.bench.soak import SoakConfig, plot_soak, soak
    from vinenav.io.outputs import claim_outputs, write_text

    for name, value in (("--duration-s", args.duration_s), ("--rate-hz", args.rate_hz)):
        if not (0 < value < math.inf):
            raise UsageError(f"{name} {value} must be > 0 and finite")
    if args.fault_every_s is not None and not (1.0 <= args.fault_every_s < math.inf):
        raise UsageError(f"--fault-every-s {args.fault_every_s} must be at least 1 and finite")
    width, height = parse_size(args.size)
    overwrite = bool(args.overwrite)
    plots = (
        [] if args.plot is None else [args.plot / "soak_rss.png", args.plot / "soak_latency.png"]
    )
    claim_outputs([args.soak_json, *plots], overwrite=overwrite)  # before the minutes of work
    cfg = SoakConfig(
        duration_s=args.duration_s,
        rate_hz=args.rate_hz,
        width=width,
        height=height,
        fault_every_s=args.fault_every_s,
        seed=args.seed,
    )
    record = soak(cfg)
    record["command"] = "vinenav bench soak " + " ".join(
        f"{k} {v}"
        for k, v in (
            ("--duration-s", f"{args.duration_s:g}"),
            ("--rate-hz", f"{args.rate_hz:g}"),
            ("--size", args.size),
        )
    )
    print_section("soak", {k: v for k, v in record.items() if k != "fault_log"})
    if args.soak_json is not None:
        text = json.dumps(record, indent=2, default=str) + "\n"
        write_text(args.soak_json, text, overwrite=overwrite)
        print(f"wrote {args.soak_json}")
    if plots:
        for path in plot_soak(record, args.plot):
            print(f"wrote {path}")
    if not record["all_faults_stopped"] or not record["commands_within_limits"]["ok"]:
        raise UsageError("a fault was not stopped, or a command left the limits (see above)")
    return 0
