"""Every shipped config (``configs/*.yaml``) works with every command that takes ``--config``.

Each command is loaded exactly as it loads itself: its parser, then its own ``load_settings``;
the cheap ones also run for real on tiny inputs.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import yaml

from vinenav.cli.main import COMMANDS, build_parser, main
from vinenav.config import SECTIONS, Loaded
from vinenav.core.settings import VinenavConfig

CONFIGS = sorted((Path(__file__).resolve().parents[1] / "configs").glob("*.yaml"))

#: command -> its arguments besides --config (a folder to write into is given)
ARGS: dict[str, Callable[[Path], list[str]]] = {
    "window": lambda tmp: [str(tmp / "d.png")],
    "calibrate": lambda tmp: [str(tmp / "d.png")],
    "config": lambda tmp: [],
    "replay": lambda tmp: [str(tmp / "run.bag")],
    "run": lambda tmp: ["--source", "sim"],
    "sim": lambda tmp: [],
    "autolabel": lambda tmp: ["--vineyard", "dormant", "--frames", "1", "--out", str(tmp)],
    "train": lambda tmp: [],
    "compare": lambda tmp: [],
}


def test_there_are_shipped_configs() -> None:
    assert {p.name for p in CONFIGS} >= {"gain2.yaml", "offset30.yaml", "paper_law.yaml"}


def _subparser(name: str) -> argparse.ArgumentParser:
    parser = build_parser(only=name)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    found: argparse.ArgumentParser = sub.choices[name]
    return found


def test_the_table_is_every_command_that_takes_a_config() -> None:
    takes = set()
    for name in COMMANDS:
        try:
            sub = _subparser(name)
        except KeyError:
            continue  # not in this build
        options = {s for a in sub._actions for s in a.option_strings}
        if "--config" in options:
            takes.add(name)
            assert "--set" in options, f"vinenav {name} takes --config but not --set"
    assert takes == set(ARGS)


def _parse(command: str, argv: list[str]) -> argparse.Namespace:
    return build_parser(only=command).parse_args([command, *argv])


def _sections(result: Any) -> dict[str, Any]:
    """What a command's load_settings gave, by section name."""
    if isinstance(result, Loaded):
        return dict(result.sections)
    if isinstance(result, VinenavConfig):
        return {"planner": result}
    return {"train": result}  # train and compare: a TrainConfig


def _value(obj: Any, dotted: str) -> Any:
    for name in dotted.split("."):
        obj = getattr(obj, name)
    return obj


def _leaves(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}.{key}" if prefix else key
        out.update(_leaves(value, name) if isinstance(value, dict) else {name: value})
    return out


@pytest.mark.parametrize("command", sorted(ARGS))
@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: p.name)
def test_each_command_loads_each_shipped_config(command: str, config: Path, tmp_path: Path) -> None:
    if command in ("train", "compare"):
        pytest.importorskip("torch")
    args = _parse(command, [*ARGS[command](tmp_path), "--config", str(config)])
    module = importlib.import_module(COMMANDS[command][0])
    sections = _sections(module.load_settings(args))
    # Every value the file gives reaches the command, in each section the command uses.
    owners = {k: s.name for s in SECTIONS.values() for k in s.top_keys()}
    for dotted, value in _leaves(yaml.safe_load(config.read_text())).items():
        top, _, rest = dotted.partition(".")
        section = owners[top]
        if section in sections:
            path = dotted if SECTIONS[section].at_root else rest
            assert _value(sections[section], path) == value, (command, dotted)
    assert set(sections) <= set(SECTIONS)


def _depth_png(path: Path) -> None:
    yy, xx = np.mgrid[0:48, 0:64]
    far = (abs(xx - 32) < 8) & (abs(yy - 28) < 6)
    cv2.imwrite(str(path), np.where(far, 7000, 1500).astype(np.uint16))


@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: p.name)
def test_window_config_replay_and_run_bag_run_with_each_shipped_config(
    config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from vinenav.io.bags import BagFamily, write_frames_bag

    _depth_png(tmp_path / "d.png")
    assert main(["window", str(tmp_path / "d.png"), "--json", "--config", str(config)]) == 0
    assert main(["config", "--config", str(config)]) == 0
    printed = yaml.safe_load(capsys.readouterr().out.split("\n", 1)[1])
    assert set(printed) >= {"camera", "control", "planner"}
    depth = cv2.imread(str(tmp_path / "d.png"), cv2.IMREAD_UNCHANGED)
    rgb = np.full((48, 64, 3), 90, np.uint8)
    bag = tmp_path / "run.bag"
    write_frames_bag(bag, BagFamily.ROS1, [(1.0 + 0.1 * i, depth, rgb) for i in range(3)])
    out = tmp_path / "out"
    replay = ["replay", str(bag), "--out", str(out), "--no-video", "--model", "none"]
    assert main([*replay, "--config", str(config)]) == 0
    csv = tmp_path / "cmds.csv"
    run = ["run", "--source", "bag", str(bag), "--csv", str(csv), "--model", "none"]
    assert main([*run, "--config", str(config)]) == 0
    assert len(csv.read_text().splitlines()) == 4  # header + 3 commands


@pytest.mark.sim
@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: p.name)
def test_sim_and_run_sim_run_with_each_shipped_config(config: Path, tmp_path: Path) -> None:
    small = ["--set", "sim.image_scale=0.25", "--set", "sim.rows_per_side=1"]
    sim = ["sim", "--episodes", "1", "--row-length", "4", "--model", "none", "--quiet"]
    assert main([*sim, *small, "--json", str(tmp_path / "s.json"), "--config", str(config)]) == 0
    csv = tmp_path / "cmds.csv"
    run = ["run", "--source", "sim", "--frames", "3", "--csv", str(csv), "--model", "none"]
    assert main([*run, *small, "--config", str(config)]) == 0
    assert len(csv.read_text().splitlines()) == 4
