"""``vinenav config``: the resolved configuration as YAML, or one error line."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from vinenav.cli import main as cli
from vinenav.config import from_mapping, to_mapping
from vinenav.core.settings import VinenavConfig


def test_prints_the_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["config"]) == 0
    out = capsys.readouterr().out
    data = yaml.safe_load(out)
    assert data == to_mapping(VinenavConfig())
    assert data["control"]["max_linear_m_s"] == 1.0
    # Every key explains itself; sections carry their dataclass's summary.
    assert "  max_linear_m_s: 1.0  # linear velocity at d = 0\n" in out
    assert "detector:  # Depth-window detector (paper, Algorithm 1).\n" in out
    assert "  roi_x: [0.0, 1.0]  # outer bound: columns as fractions of the width\n" in out


def test_output_is_a_valid_config_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "in.yaml"
    src.write_text("planner:\n  mode: depth\nobstacle:\n  near_mm: 600\n")
    assert cli.main(["config", "--config", str(src)]) == 0
    data = yaml.safe_load(capsys.readouterr().out)
    cfg = from_mapping(VinenavConfig, data)
    assert cfg.planner.mode == "depth" and cfg.obstacle.near_mm == 600
    assert cfg.detector == VinenavConfig().detector


def test_unknown_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "in.yaml"
    src.write_text("obstacle:\n  near: 600\n")
    assert cli.main(["config", "--config", str(src)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(
        f"ERROR: {src}: obstacle.near: unknown key (known keys: corridor_half_width_m, "
    )
    assert err.count("\n") == 1


def test_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["config", "--config", str(tmp_path / "x.yaml")]) == 1
    assert (
        capsys.readouterr().err == f"ERROR: {tmp_path / 'x.yaml'}: configuration file not found\n"
    )


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (
            b"control:\n  max_linear_m_s: 0.5\ncontrol:\n  max_linear_m_s: 2.0\n",
            "control: duplicate key (lines 1 and 3); each key may appear once",
        ),
        (
            b"\x89PNG\r\n\x1a\n\x00\x00",
            "not UTF-8 text (byte 0x89 at offset 0); a configuration is a YAML text file",
        ),
        (b"a: " + b"[" * 5000 + b"]" * 5000, "not valid YAML (nested too deeply)"),
    ],
)
def test_unreadable_files_give_one_line_naming_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes, message: str
) -> None:
    src = tmp_path / "in.yaml"
    src.write_bytes(content)
    assert cli.main(["config", "--config", str(src)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"ERROR: {src}: {message}")
    assert err.count("\n") == 1


def test_a_device_is_refused_not_read(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["config", "--config", "/dev/urandom"]) == 1
    assert capsys.readouterr().err == (
        "ERROR: /dev/urandom: not a regular file (a configuration is a YAML file)\n"
    )
