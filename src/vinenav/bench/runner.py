"""Running bench sections: in this process, or each in a fresh interpreter.

A fresh interpreter per section gives each the same clean start (no warm caches or threads
from the others), and keeps apart libraries that cannot share a process: Mesa's llvmpipe
(the render section) and Triton (loaded by torch) both bring an LLVM, and Triton's loaded
after Mesa's segfaults. The child is ``python -m vinenav.bench.runner NAME OUT [--quick]``.
"""

from __future__ import annotations

import datetime
import json
import logging
import os
import platform
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from vinenav.bench import SECTIONS
from vinenav.errors import UsageError

log = logging.getLogger(__name__)


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    import cv2
    import numpy as np

    return {
        "machine": platform.machine(),
        "system": platform.platform(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "opencv": cv2.__version__,
        "when": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def select(only: str | None) -> list[str]:
    """The section names of a comma-separated list (all when None), in the order given."""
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


def run_section(name: str, quick: bool = False) -> dict[str, Any]:
    """One section's record in this process: ``{"skipped": ...}`` when a package it needs is
    not installed, ``{"error": ...}`` when it raised (one broken section must not hide the
    others)."""
    try:
        return dict(SECTIONS[name].run(quick))
    except ModuleNotFoundError as exc:
        return {"skipped": f"needs {exc.name}, which is not installed"}
    except Exception as exc:  # noqa: BLE001 - recorded, and the command fails at the end
        log.debug("bench section %s failed", name, exc_info=True)
        return {"error": f"{type(exc).__name__}: {exc}"}


def run_section_isolated(name: str, quick: bool = False) -> dict[str, Any]:
    """One section's record, run in a fresh interpreter (see the module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "section.json"
        cmd = [sys.executable, "-m", "vinenav.bench.runner", name, str(out)]
        if quick:
            cmd.append("--quick")
        proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, check=False)
        if out.exists():
            record: dict[str, Any] = json.loads(out.read_text(encoding="utf-8"))
            return record
        return {"error": f"the section's process exited with code {proc.returncode}"}


def run_sections(
    names: Sequence[str],
    quick: bool = False,
    on_record: Callable[[str, dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """``{"machine": ..., "sections": {name: record}}``; several sections run each in its own
    interpreter, a single one in this process. ``on_record(name, record)`` is called as each
    section finishes (a full run takes minutes)."""
    results: dict[str, Any] = {"machine": machine(), "sections": {}}
    run = run_section_isolated if len(names) > 1 else run_section
    for name in names:
        log.info("bench section %s", name)
        record = run(name, quick)
        results["sections"][name] = record
        if on_record is not None:
            on_record(name, record)
    return results


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    quick = "--quick" in args
    args = [a for a in args if a != "--quick"]
    if len(args) != 2 or args[0] not in SECTIONS:
        print("usage: python -m vinenav.bench.runner SECTION OUT.json [--quick]", file=sys.stderr)
        return 2
    record = run_section(args[0], quick)
    Path(args[1]).write_text(json.dumps(record, indent=2, default=str) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
