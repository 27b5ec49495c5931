"""``vinenav dataset``: build labelled image data sets (from video or the simulator) and
split them (the paper's random 70/15/15, or by vineyard type for the cross-domain test)."""

from __future__ import annotations

import argparse
from collections import Counter

from vinenav.cli.options import add_overwrite_option
from vinenav.errors import UsageError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("dataset", help="build labelled image data sets (video, simulator), split")
    s = p.add_subparsers(dest="dataset_command", metavar="SUBCOMMAND", required=True)

    v = s.add_parser("from-video", help="keep the sharpest of every N frames of a video")
    v.add_argument("video")
    v.add_argument("--label", required=True, choices=("left", "center", "right"))
    v.add_argument("--out", required=True, help="data-set folder (created or appended to)")
    v.add_argument("--every", type=int, default=6, help="group size (paper: 6)")
    v.add_argument("--domain", default="", help="vineyard type of this video")
    add_overwrite_option(v)
    v.set_defaults(func=run_video)

    y = s.add_parser("synth", help="labelled frames from the MuJoCo vineyard simulator")
    y.add_argument("--out", required=True)
    y.add_argument(
        "--n", type=int, required=True, help="number of row frames (--ood-share adds more)"
    )
    y.add_argument("--vineyard", nargs="+", metavar="PRESET", help="presets (default: all)")
    y.add_argument("--size", type=int, nargs=2, metavar=("H", "W"), default=(240, 320))
    y.add_argument("--seed", type=int, default=0)
    y.add_argument(
        "--style",
        choices=("classic", "randomized"),
        default="classic",
        help="classic: the paper's frames (centre 0+-7 deg, sides 45+-10); randomized: "
        "continuous yaw -60..60 deg (classes at +-10), field of view 40-100 deg, mount height "
        "0.3-1.5 m, pitch +-15, roll +-5, blur, noise, JPEG, procedural textures and colours "
        "of every part, leaf density, weeds, stones, tyre tracks, row-end objects",
    )
    y.add_argument(
        "--ood-share",
        type=float,
        default=0.0,
        help="randomized: add SHARE x N frames with no row in view on top of the N row frames "
        "(headland, wall, sky, a person, noise; source 'ood', trained to a uniform target)",
    )
    y.add_argument(
        "--frames-per-vineyard", type=int, default=60, help="frames from each vineyard built"
    )
    y.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the data set in --out: its manifest goes first (so that an interrupted run "
        "leaves no manifest naming replaced images), images of the same name are replaced",
    )
    y.set_defaults(func=run_synth)

    x = s.add_parser(
        "proxy",
        help="the held-out sim-to-real proxy: rows drawn by an independent renderer (test only)",
    )
    x.add_argument(
        "--out", required=True, help="data-set folder (its manifest.csv is kept unless --overwrite)"
    )
    x.add_argument("--n", type=int, required=True, help="scenes; each is written twice (mirrored)")
    x.add_argument("--seed", type=int, default=0)
    x.add_argument("--boundary-deg", type=float, default=10.0, help="|yaw| below it is center")
    x.add_argument(
        "--margin-deg", type=float, default=3.0, help="no yaw within this of the boundary"
    )
    x.add_argument("--size", type=int, nargs=2, metavar=("H", "W"), default=(240, 320))
    x.add_argument("--style", nargs="+", help="looks to draw (default: all)")
    add_overwrite_option(x)
    x.set_defaults(func=run_proxy)

    t = s.add_parser("split", help="write the split column of a data set's manifest")
    t.add_argument("dir")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument(
        "--fractions", type=float, nargs=3, default=(0.70, 0.15, 0.15), metavar=("TR", "VA", "TE")
    )
    t.add_argument("--by-domain", metavar="DOMAIN", help="train on this domain, test on the rest")
    t.add_argument(
        "--share", type=float, help="with --by-domain: train+val use this share of all samples"
    )
    t.add_argument("--val-fraction", type=float, default=0.15, help="with --by-domain")
    t.add_argument(
        "--overwrite", action="store_true", help="replace the split a manifest already has"
    )
    t.set_defaults(func=run_split)


def run_video(args: argparse.Namespace) -> int:
    from vinenav.datasets.video import frames_from_video

    samples = frames_from_video(
        args.video, args.label, args.out, args.every, args.domain, overwrite=args.overwrite
    )
    print(f"[dataset] {args.video}: kept {len(samples)} frames as '{args.label}' in {args.out}")
    return 0


def run_synth(args: argparse.Namespace) -> int:
    try:
        from vinenav.sim.synth import generate_dataset
        from vinenav.sim.vineyard import PRESETS
    except ModuleNotFoundError as exc:
        raise UsageError(
            f"'vinenav dataset synth' needs the simulator ({exc.name} missing)"
        ) from exc
    if args.n < 1:
        raise UsageError(f"--n must be at least 1, got {args.n}")
    from pathlib import Path

    from vinenav.errors import OutputError

    manifest = Path(args.out) / "manifest.csv"
    if manifest.exists() and not args.overwrite:  # before the simulator starts: nothing changes
        raise OutputError(
            f"{manifest} exists: give 'dataset synth' a new or empty folder, or --overwrite"
        )
    presets = list(args.vineyard or PRESETS)
    unknown = [p for p in presets if p not in PRESETS]
    if unknown:
        raise UsageError(f"unknown vineyard preset {unknown[0]!r} (known: {', '.join(PRESETS)})")
    if manifest.exists():
        # Asked for. Images are rewritten under the same names: a manifest left in place by an
        # interrupted run would give them the old labels.
        manifest.unlink()
        print(f"[dataset] --overwrite: removed {manifest}; images not rewritten stay in the folder")
    samples = generate_dataset(
        args.out,
        args.n,
        presets,
        args.seed,
        size=tuple(args.size),
        style=args.style,
        frames_per_vineyard=args.frames_per_vineyard,
        ood_share=args.ood_share,
    )
    counts = Counter("ood" if s.source == "ood" else s.label for s in samples)
    print(f"[dataset] wrote {len(samples)} frames to {args.out}: {dict(counts)}")
    return 0


def run_proxy(args: argparse.Namespace) -> int:
    from pathlib import Path

    from vinenav.datasets.proxy import STYLES, ProxyConfig, write_proxy
    from vinenav.io.outputs import claim_outputs

    if args.n < 1:
        raise UsageError(f"--n must be at least 1, got {args.n}")
    out = Path(args.out)
    claim_outputs(
        [out / "manifest.csv", out / "truth.csv", out / "proxy.json"], overwrite=args.overwrite
    )
    try:
        config = ProxyConfig(
            boundary_deg=args.boundary_deg,
            margin_deg=args.margin_deg,
            size=(args.size[0], args.size[1]),
            styles=tuple(args.style or STYLES),
        )
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    samples = write_proxy(out, args.n, args.seed, config)
    counts = Counter(s.label for s in samples)
    print(
        f"[dataset] wrote {len(samples)} proxy frames ({args.n} mirrored pairs) to {out}: "
        f"{dict(counts)}"
    )
    return 0


def run_split(args: argparse.Namespace) -> int:
    from vinenav.datasets.layout import random_split, read_manifest, write_manifest
    from vinenav.datasets.splits import share_domain_split
    from vinenav.errors import OutputError
    from vinenav.io.outputs import OVERWRITE_HINT

    samples = read_manifest(args.dir)
    if not samples:
        raise UsageError(f"{args.dir}: the manifest has no samples")
    # The split column is this command's output: an existing split is kept unless
    # --overwrite (the manifest is rewritten under a temporary name, then renamed).
    split = sum(1 for s in samples if s.split)
    if split and not args.overwrite:
        raise OutputError(
            f"{args.dir}/manifest.csv already has a split ({split} of {len(samples)} samples); "
            f"{OVERWRITE_HINT}"
        )
    if args.share is not None and not args.by_domain:
        raise UsageError("--share needs --by-domain")
    if args.by_domain:
        samples = share_domain_split(
            samples, args.by_domain, args.seed, args.share, args.val_fraction
        )
    else:
        samples = random_split(samples, args.seed, tuple(args.fractions))
    write_manifest(args.dir, samples)
    counts = Counter(s.split or "unused" for s in samples)
    print(f"[dataset] {args.dir}: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 0
