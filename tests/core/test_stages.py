"""The per-stage clock of the planner (vinenav.core.stages)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vinenav.core.planner import Planner
from vinenav.core.settings import VinenavConfig
from vinenav.core.stages import STAGES, StageClock
from vinenav.synthetic.scenes import RowScene, render


def test_marks_add_the_time_since_the_previous_mark() -> None:
    clock = StageClock(now=iter((10.0, 10.5, 11.0, 11.25)).__next__)
    clock.start()
    # A stage marked twice in a frame gets both shares; the others read 0.
    clock.mark("frames")
    clock.mark("detector")
    clock.mark("frames")
    clock.stop()
    frame = clock.frames[0]
    assert list(frame) == list(STAGES)
    assert frame["frames"] == pytest.approx(0.5 + 0.25)
    assert frame["detector"] == pytest.approx(0.5)
    assert frame["obstacle"] == 0.0
    assert clock.median_ms()["frames"] == pytest.approx(750.0)


def test_unknown_stages_and_empty_clocks_are_refused() -> None:
    clock = StageClock()
    clock.start()
    with pytest.raises(ValueError, match=r"^unknown stage 'lane' \(expected one of frames, "):
        clock.mark("lane")
    with pytest.raises(ValueError, match="^no frames timed$"):
        clock.median_ms()


def test_the_planner_marks_its_stages_and_gives_the_same_commands() -> None:
    cfg = VinenavConfig()
    cfg = replace(cfg, planner=replace(cfg.planner, mode="depth"))
    depth, _ = render(RowScene(noise_k=0.01), cfg.camera.color, 0)
    plain, timed = Planner(cfg), Planner(cfg)
    timed.stage_clock = StageClock()
    for i in range(3):
        a, b = plain.step(depth, stamp_s=0.1 * i), timed.step(depth, stamp_s=0.1 * i)
        assert (a.linear_m_s, a.angular_rad_s, a.reason) == (
            b.linear_m_s,
            b.angular_rad_s,
            b.reason,
        )
    assert a.window is not None  # the depth path ran to the end: every stage was marked
    assert len(timed.stage_clock.frames) == 3
    for frame in timed.stage_clock.frames:
        ran = [s for s in STAGES if frame[s] > 0.0]
        assert ran == [s for s in STAGES if s != "backup"]
        assert sum(frame.values()) > 0.0
    # A frame stopped before the detector (nothing valid: obstacle-free, no window) still
    # gives a full record, with zero for what did not run.
    timed.step(np.zeros_like(depth), stamp_s=1.0)
    assert timed.stage_clock.frames[-1]["law_lane"] == 0.0
