"""``vinenav samples OUT_DIR``: the synthetic sample frames the detector must handle."""

from __future__ import annotations

import argparse
from pathlib import Path

from vinenav.cli.main import COMMANDS
from vinenav.cli.options import add_overwrite_option


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "samples",
        help=COMMANDS["samples"][1],
        description="Write NAME_depth.png (16-bit, mm) and NAME_rgb.png for each sample scene "
        "(centred, offset and yawed, sky, canopy gap, far row end, holes, wash-out, obstacle); "
        "then 'vinenav window OUT_DIR/*_depth.png --overlay DIR' shows what the depth layer "
        "makes of them.",
    )
    p.add_argument("out_dir", type=Path, help="folder for the PNGs (e.g. runs/samples)")
    p.add_argument("--seed", type=int, default=0, help="noise seed")
    p.add_argument(
        "--plot-control", type=Path, metavar="PNG", help="also plot the control law (matplotlib)"
    )
    add_overwrite_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from vinenav.io.outputs import claim_outputs
    from vinenav.synthetic.samples import output_paths, plot_control_law, write_samples

    # Claimed first: an earlier run's PNGs are kept unless --overwrite.
    claim_outputs([*output_paths(args.out_dir), args.plot_control], overwrite=args.overwrite)
    for path in write_samples(args.out_dir, seed=args.seed):
        print(path)
    if args.plot_control is not None:
        print(plot_control_law(args.plot_control))
    return 0
