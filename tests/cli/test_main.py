"""The command registry: one ERROR line and exit code 1, never a traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from vinenav.cli import main as cli
from vinenav.errors import UsageError


def test_unknown_subcommand_exits_with_usage(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["no-such-command"])
    assert exc.value.code == 2
    assert "invalid choice: 'no-such-command'" in capsys.readouterr().err


def test_missing_optional_dependency_is_one_error_line(capsys: pytest.CaptureFixture[str]) -> None:
    run = cli._missing("sim", "mujoco")
    import argparse

    parser = argparse.ArgumentParser()
    parser.set_defaults(func=run)
    args = parser.parse_args([])
    with pytest.raises(UsageError, match=r"'vinenav sim' needs the Python package 'mujoco'"):
        args.func(args)


def test_version_runs_as_a_module() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "vinenav", "--version"], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "vinenav 0.1.0"
