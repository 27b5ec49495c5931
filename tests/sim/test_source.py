"""The simulator as a closed-loop frame source for the one drive loop."""

from __future__ import annotations

import pytest

from vinenav.core.planner import Planner
from vinenav.core.settings import PlannerConfig, VinenavConfig
from vinenav.core.types import Command
from vinenav.io.drive import drive
from vinenav.sim.config import SimConfig
from vinenav.sim.env import TIMEOUT, VineyardEnv
from vinenav.sim.source import SimSource
from vinenav.sim.wrappers import TimeLimit

pytestmark = pytest.mark.sim

TINY = SimConfig(row_length_m=8.0, image_scale=0.1, rows_per_side=1)
POSE = {"pose": (2.0, 0.0, 0.0)}


def test_drive_runs_one_episode_to_its_outcome() -> None:
    planner = Planner(VinenavConfig(planner=PlannerConfig(mode="depth", model="none")))
    stamps: list[float] = []
    with TimeLimit(VineyardEnv(TINY), 0.3) as env:
        source = SimSource(env, seed=1, options=POSE)
        stats = drive(source, planner, lambda f, c: stamps.append(f.stamp_s))
        # 10 Hz: frames at 0, 0.1 and 0.2 s; the third command brings the time to 0.3 s.
        assert stats.frames == 3 and stamps == pytest.approx([0.0, 0.1, 0.2])
        assert source.outcome == TIMEOUT


def test_one_feedback_per_frame() -> None:
    with VineyardEnv(TINY) as env:
        frames = iter(SimSource(env, seed=1, options=POSE))
        next(frames)
        with pytest.raises(RuntimeError, match=r"call feedback\(command\) after each frame"):
            next(frames)
        source = SimSource(env, seed=1, options=POSE)
        frames = iter(source)
        next(frames)
        source.feedback(Command.stop("a"))
        with pytest.raises(RuntimeError, match=r"one feedback\(command\) per frame"):
            source.feedback(Command.stop("b"))
