"""``--config`` and ``--set KEY=VALUE``: the options every configurable command shares."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from vinenav.cli.main import main
from vinenav.config import ConfigError

H, W = 48, 64


def corridor(window_x: int) -> np.ndarray:
    """A row end: a 16 x 12 px far box centred on ``window_x`` (d = window_x - 32)."""
    yy, xx = np.mgrid[0:H, 0:W]
    dx = np.maximum(np.maximum(window_x - 8 - xx, xx - (window_x + 7)), 0)
    dy = np.maximum(np.maximum(24 - yy, yy - 35), 0)
    dist = np.maximum(dx, dy)
    return np.where(dist == 0, 7000, np.maximum(1000, 3400 - 40 * dist)).astype(np.uint16)


def test_set_changes_a_planner_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "d.png"
    cv2.imwrite(str(png), corridor(48))
    paper = ["--set", "lane.gain_rad_s_per_m=0"]
    assert main(["window", str(png), "--json", *paper]) == 0
    first = json.loads(capsys.readouterr().out)["command"]
    assert main(["window", str(png), "--json", *paper, "--set", "control.max_angular_rad_s=2"]) == 0
    second = json.loads(capsys.readouterr().out)["command"]
    # d = +16 px of 64: w = -w_max (16/32)^2 = -0.25 rad/s at w_max 1, -0.5 at 2; v unchanged.
    assert first["angular"] == pytest.approx(-0.25)
    assert second["angular"] == pytest.approx(-0.5)
    assert second["linear"] == first["linear"] == pytest.approx(0.75)


def test_set_comes_after_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "c.yaml"
    cfg.write_text("control:\n  max_angular_rad_s: 2.0\nplanner:\n  mode: cnn\n")
    sets = ["--set", "control.max_angular_rad_s=3", "--set", "planner.mode=depth"]
    assert main(["config", "--config", str(cfg), *sets, "--set", "sim.vineyard=dormant"]) == 0
    printed = yaml.safe_load(capsys.readouterr().out)
    assert printed["control"]["max_angular_rad_s"] == 3.0
    assert printed["planner"]["mode"] == "depth"
    assert printed["sim"]["vineyard"] == "dormant"  # a --set section is printed too


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--set", "control.max_angular_rad_s=9"],
            "ERROR: --set: control.max_angular_rad_s: 9.0 is above the maximum 4.0\n",
        ),
        (
            ["--set", "control.speed=1"],
            "ERROR: --set: control.speed: unknown key (known keys: max_angular_accel_rad_s2, "
            "max_angular_rad_s, max_linear_accel_m_s2, max_linear_m_s, smoothing_alpha)\n",
        ),
        (
            ["--set", "planner.mode=fast"],
            "ERROR: --set: planner.mode: 'fast' is not one of 'dual', 'depth', 'cnn'\n",
        ),
        (
            ["--set", "controls.max_linear_m_s=1"],
            "ERROR: --set: controls: no such section (known sections: autolabel, block, camera, "
            "cnn, control, detector, lane, obstacle, perturb, planner, ros, row_end, sim, train)\n",
        ),
        (
            ["--set", "control.max_linear_m_s"],
            "ERROR: --set control.max_linear_m_s: 'control.max_linear_m_s': expected "
            "dotted.key=value (e.g. control.max_linear_m_s=0.5)\n",
        ),
    ],
)
def test_a_bad_set_is_one_error_line(
    tmp_path: Path, argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    png = tmp_path / "d.png"
    cv2.imwrite(str(png), corridor(48))
    assert main(["window", str(png), *argv]) == 1
    assert capsys.readouterr().err == message


def test_replay_refuses_a_set_of_a_section_it_does_not_use(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from vinenav.io.bags import BagFamily, write_frames_bag

    bag = tmp_path / "run.bag"
    rgb = np.zeros((H, W, 3), np.uint8)
    write_frames_bag(bag, BagFamily.ROS1, [(1.0, corridor(48), rgb)])
    assert main(["replay", str(bag), "--no-video", "--set", "sim.vineyard=dormant"]) == 1
    assert capsys.readouterr().err == (
        "ERROR: --set: sim.vineyard: the 'sim' section is not used here (used: planner)\n"
    )


@pytest.mark.parametrize("command", ["run", "replay", "sim"])
def test_provider_and_threads_flags_set_the_runtime_keys(command: str) -> None:
    import importlib

    from vinenav.cli.main import build_parser

    module = importlib.import_module(f"vinenav.cli.{command}")
    first = {"run": ["--source", "sim"], "replay": ["rec.bag"], "sim": []}[command]
    flags = ["--provider", "tensorrt", "--provider", "cuda", "--threads", "3"]
    args = build_parser(command).parse_args([command, *first, *flags])
    loaded = module.load_settings(args)
    cfg = loaded if command == "replay" else loaded["planner"]
    assert (cfg.planner.providers, cfg.planner.threads) == (("tensorrt", "cuda"), 3)
    args = build_parser(command).parse_args([command, *first, "--threads", "0"])
    with pytest.raises(ConfigError, match=r"planner.threads: 0 is below the minimum 1"):
        module.load_settings(args)
