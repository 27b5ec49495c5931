"""The command registry: one ERROR line and exit code 1, never a traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from vinenav.cli import main as cli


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
    with pytest.raises(cli.CliError, match=r"'vinenav sim' needs the Python package 'mujoco'"):
        args.func(args)


def test_version_runs_as_a_module() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "vinenav", "--version"], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "vinenav 0.1.0"


@pytest.mark.parametrize("name", sorted(cli.COMMANDS))
def test_every_registry_entry_imports_and_registers(
    name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    # A dead entry (a module that does not exist) would otherwise be skipped in silence.
    import argparse
    import importlib

    module_name, help_text = cli.COMMANDS[name]
    module = importlib.import_module(module_name)
    sub = argparse.ArgumentParser().add_subparsers()
    module.register(sub)
    assert list(sub.choices) == [name] and help_text
    with pytest.raises(SystemExit) as exc:
        cli.main([name, "--help"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: vinenav {name} ")


def test_the_new_commands_answer_help(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (
        ["samples", "--help"],
        ["experiment", "field", "--help"],
        ["bench", "middleware", "--help"],
    ):
        with pytest.raises(SystemExit) as exc:
            cli.main(argv)
        assert exc.value.code == 0
        assert capsys.readouterr().out.startswith(f"usage: vinenav {' '.join(argv[:-1])}")
