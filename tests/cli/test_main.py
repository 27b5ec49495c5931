"""The command registry and main(): a user error is one ERROR line (exit 1), a bug says so
(exit 3); -v shows the traceback and INFO logs."""

from __future__ import annotations

import argparse
import logging
import subprocess
import sys
from pathlib import Path

import pytest

from vinenav.cli import main as cli
from vinenav.errors import ConfigError, UsageError


def test_unknown_subcommand_exits_with_usage(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["no-such-command"])
    assert exc.value.code == 2
    assert "invalid choice: 'no-such-command'" in capsys.readouterr().err


def test_missing_optional_dependency_is_one_error_line(capsys: pytest.CaptureFixture[str]) -> None:
    run = cli._missing("sim", "mujoco")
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


def _command(sub: argparse._SubParsersAction, name: str, exc: BaseException) -> None:  # type: ignore[type-arg]
    def run(_args: argparse.Namespace) -> int:
        raise exc

    sub.add_parser(name).set_defaults(func=run)


@pytest.fixture
def failing(monkeypatch: pytest.MonkeyPatch) -> None:
    """Two commands that fail: one with a user error, one with a bug."""
    real = cli.build_parser

    def build(only: str | None = None) -> argparse.ArgumentParser:
        parser = real("config")
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        _command(sub, "user", ConfigError("lane.gain_rad_s_per_m: -1.0 is below the minimum 0.0"))
        _command(sub, "bug", KeyError("colour"))
        return parser

    monkeypatch.setattr(cli, "build_parser", build)


def test_a_vinenav_error_is_one_line(failing: None, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["user"]) == cli.USER_ERROR == 1
    assert capsys.readouterr().err == (
        "ERROR: lane.gain_rad_s_per_m: -1.0 is below the minimum 0.0\n"
    )


def test_a_user_error_with_verbose_shows_the_traceback(
    failing: None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["-v", "user"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("Traceback (most recent call last):\n")
    assert err.endswith("ERROR: lane.gain_rad_s_per_m: -1.0 is below the minimum 0.0\n")


def test_any_other_exception_is_a_bug(failing: None, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["bug"]) == cli.BUG == 3
    assert capsys.readouterr().err == (
        "ERROR: bug in vinenav: KeyError: 'colour' (run with -v for the traceback)\n"
    )


def test_a_bug_with_verbose_shows_the_traceback(
    failing: None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["--verbose", "bug"]) == 3
    err = capsys.readouterr().err
    assert err.startswith("Traceback (most recent call last):\n")
    assert "    raise exc\nKeyError: 'colour'\n" in err
    assert err.endswith("ERROR: bug in vinenav: KeyError: 'colour'\n")


def test_a_missing_file_is_a_user_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["window", str(tmp_path / "gone.png")]) == 1
    assert capsys.readouterr().err == f"ERROR: {tmp_path / 'gone.png'}: no such file\n"


@pytest.mark.parametrize(
    ("flags", "level"), [([], "WARNING"), (["-v"], "INFO"), (["-vv"], "DEBUG")]
)
def test_verbose_sets_the_log_level(
    flags: list[str], level: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main([*flags, "config"]) == 0
    log = logging.getLogger("vinenav")
    assert logging.getLevelName(log.level) == level
    handlers = [h for h in log.handlers if isinstance(h, cli._CliHandler)]
    assert len(handlers) == 1  # a second main() replaces the first one's handler
    logging.getLogger("vinenav.test").info("seen with -v")
    assert ("INFO vinenav.test: seen with -v\n" in capsys.readouterr().err) == bool(flags)
