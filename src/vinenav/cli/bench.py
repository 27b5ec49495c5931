"""``vinenav bench``: speed (and accuracy) figures as JSON, one thread.

Sections are ``"name": "module:function"``; each function returns a JSON-able dict and may
take ``quick: bool`` (fewer repeats). A section whose module is missing (its extra is not
installed, or it is not written yet) is skipped with a note.
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import inspect
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from vinenav.cli.main import COMMANDS
from vinenav.errors import UsageError

SECTIONS: dict[str, str] = {
    "depth": "vinenav.bench.depth:bench_depth",
    "render": "vinenav.bench.render:bench_render",
    "cnn": "vinenav.bench.cnn:bench_cnn",
    "pipeline": "vinenav.bench.cnn:bench_pipeline",
}


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "bench",
        help=COMMANDS["bench"][1],
        description="Run benchmark sections on one thread and print a table; "
        f"sections: {', '.join(SECTIONS)}.",
    )
    p.add_argument("--json", type=Path, metavar="OUT", help="also write the results here")
    p.add_argument("--only", metavar="SECTIONS", help="comma-separated sections (default: all)")
    p.add_argument("--quick", action="store_true", help="fewer repeats (a smoke test)")
    p.set_defaults(func=run)


def machine() -> dict[str, Any]:
    import cv2
    import numpy as np

    return {
        "machine": platform.machine(),
        "system": platform.platform(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "opencv": cv2.__version__,
        "when": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }


def selected(only: str | None) -> list[str]:
    if only is None:
        return list(SECTIONS)
    names = [n.strip() for n in only.split(",") if n.strip()]
    unknown = [n for n in names if n not in SECTIONS]
    if unknown or not names:
        raise UsageError(
            f"unknown bench section {', '.join(repr(n) for n in unknown) or repr(only)} "
            f"(known: {', '.join(SECTIONS)})"
        )
    return names


def run_section(target: str, quick: bool) -> dict[str, Any]:
    module_name, _, func_name = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        return {"skipped": f"{module_name} unavailable ({exc.name} not installed or not built)"}
    func = getattr(module, func_name, None)
    if func is None:
        return {"skipped": f"{target} not found"}
    kwargs = {"quick": True} if quick and "quick" in inspect.signature(func).parameters else {}
    try:
        return dict(func(**kwargs))
    except Exception as exc:  # noqa: BLE001 - one broken section must not hide the others
        return {"error": f"{type(exc).__name__}: {exc}"}


def run_section_isolated(name: str, quick: bool) -> dict[str, Any]:
    """Run one section in a fresh interpreter.

    Each section then starts from the same clean process (no warm caches or threads from
    the others), and libraries that cannot share a process cannot crash each other:
    Mesa's llvmpipe (the render section) and Triton (loaded by torch) both bring an LLVM,
    and Triton's loaded after Mesa's segfaults.
    """
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "section.json"
        cmd = [sys.executable, "-m", "vinenav", "bench", "--only", name, "--json", str(out)]
        if quick:
            cmd.append("--quick")
        proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, check=False)
        if out.exists():
            section: dict[str, Any] = json.loads(out.read_text(encoding="utf-8"))["sections"][name]
            return section
        return {"error": f"the section's process exited with code {proc.returncode}"}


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


def run(args: argparse.Namespace) -> int:
    names = selected(args.only)
    results: dict[str, Any] = {"machine": machine(), "sections": {}}
    failed = False
    for name in names:
        print(f"== {name}", file=sys.stderr, flush=True)
        if len(names) > 1:
            out = run_section_isolated(name, args.quick)
        else:
            out = run_section(SECTIONS[name], args.quick)
        results["sections"][name] = out
        failed |= "error" in out
        width = max((len(k) for k, _ in flatten(out)), default=0)
        print(f"[{name}]")
        for key, value in flatten(out):
            print(f"  {key:<{width}}  {_fmt(value)}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2, default=str) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    if failed:
        raise UsageError("some bench sections failed (see 'error' above)")
    return 0
