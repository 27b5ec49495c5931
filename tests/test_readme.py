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
    assert done.stdout == expected, (
        "the README's example now prints something else; update its text block to:\n" + done.stdout
    )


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
