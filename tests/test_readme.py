"""The README stays short, true and generated where it shows figures.

Its Python example is run as a user would run it (a fresh interpreter, this checkout's
package) and must print what the README says it prints; its results table must be exactly what
scripts/docsgen.py makes of docs/results/*.json.
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")
FENCE = re.compile(r"^```(\w*)\n(.*?)^```$", re.MULTILINE | re.DOTALL)


def docsgen() -> ModuleType:
    spec = importlib.util.spec_from_file_location("docsgen", ROOT / "scripts" / "docsgen.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["docsgen"] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def blocks(lang: str) -> list[str]:
    return [body for kind, body in FENCE.findall(README) if kind == lang]


def test_readme_is_under_300_lines() -> None:
    assert len(README.splitlines()) < 300


def test_the_two_commands_come_first() -> None:
    first = blocks("bash")[0]
    assert (
        "bash scripts/install.sh && .venv/bin/vinenav sim --episodes 3 --report reports/sim\n"
        in first
    )
    assert "bash scripts/install.sh && bash scripts/test.sh\n" in first
    assert README.index(first) < README.index("## What it is")


def test_python_example_prints_what_the_readme_says(tmp_path: Path) -> None:
    (code,) = blocks("python")
    (expected,) = blocks("text")
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    done = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    hint = "the README's example now prints something else; update its text block to:\n"
    assert _exact_part(done.stdout) == _exact_part(expected), hint + done.stdout
    # The CNN's figures come from INT8 kernels that round differently on different CPUs
    # (0.58 on an AMD EPYC against 0.43 on an Intel Xeon, seen with one model): the words
    # must match exactly, the probability within 0.15 and the bearing within 2 degrees.
    got, want = _cnn_figures(done.stdout), _cnn_figures(expected)
    assert abs(got[0] - want[0]) <= 0.15, hint + done.stdout
    if got[1] is not None and want[1] is not None:
        assert abs(got[1] - want[1]) <= 0.15, hint + done.stdout
    if got[2] is not None and want[2] is not None:
        assert abs(got[2] - want[2]) <= 2.0, hint + done.stdout


CNN_FIGURES = re.compile(r"cnn (\w+) ([0-9.]+)(, row ([0-9.]+))?(, row bearing ([+-][0-9.]+) deg)?")


def _cnn_figures(text: str) -> tuple[float, float | None, float | None]:
    """The top probability, the adjacent classes' mass (the row gate) and the bearing."""
    match = CNN_FIGURES.search(text)
    assert match is not None, f"no 'cnn LABEL P' in {text!r}"
    row = None if match[4] is None else float(match[4])
    return float(match[2]), row, None if match[6] is None else float(match[6])


def _exact_part(text: str) -> str:
    return CNN_FIGURES.sub(
        lambda m: (
            f"cnn {m[1]} P" + (", row R" if m[3] else "") + (", row bearing B deg" if m[5] else "")
        ),
        text,
    )


def test_cnn_figures_are_read_from_the_example_line() -> None:
    line = "no valid depth; cnn center 0.66, row bearing -1.5 deg\n"
    assert _cnn_figures(line) == (0.66, None, -1.5)
    assert _exact_part(line) == "no valid depth; cnn center P, row bearing B deg\n"
    assert _exact_part(line.replace("center", "left")) != _exact_part(line)
    stop = "no valid depth; cnn center 0.45 below 0.60\n"
    assert _cnn_figures(stop) == (0.45, None, None)
    assert _exact_part(stop) == "no valid depth; cnn center P below 0.60\n"
    gate = "no valid depth; cnn center 0.45, row 0.73 below 0.85: holding\n"
    assert _cnn_figures(gate) == (0.45, 0.73, None)
    assert _exact_part(gate) == "no valid depth; cnn center P, row R below 0.85: holding\n"


def test_results_table_is_the_generators_output() -> None:
    gen = docsgen()
    assert gen.with_table(README, gen.readme_table()) == README, (
        "README.md's results table differs from docs/results/*.json: "
        "run 'python scripts/docsgen.py readme' and commit the README"
    )


def test_no_tracker_vocabulary_and_no_uncommitted_paths() -> None:
    assert not re.search(r"\bissues?\b", README, re.IGNORECASE)
    assert "runs/" not in README  # git ignores runs/: a reader could find nothing there


def test_every_local_link_exists() -> None:
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", README):
        if "://" in target:
            continue
        assert (ROOT / target).exists(), f"README links to {target}, which does not exist"
