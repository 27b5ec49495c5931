"""Frozen-camera stop: the same picture with fresh stamps, or a stuck stamp (review finding 14)."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from vinenav.core.frozen import FrozenCamera
from vinenav.core.planner import Planner
from vinenav.core.settings import LaneConfig, PlannerConfig, VinenavConfig
from vinenav.core.types import LABELS, Source
from vinenav.synthetic.scenes import corridor_frame

SHAPE = (480, 640)
WINDOW = corridor_frame(SHAPE, [(400, 200, 80, 80)])  # d = +120 px: drives
RGB = np.zeros((*SHAPE, 3), np.uint8)


def config(max_frozen_s: float = 0.5) -> VinenavConfig:
    return dataclasses.replace(
        VinenavConfig(),
        lane=LaneConfig(gain_rad_s_per_m=0.0),
        planner=PlannerConfig(mode="dual", max_frozen_s=max_frozen_s),
    )


def noisy(rng: np.random.Generator) -> np.ndarray:
    """WINDOW as a live camera sends it: +-1 mm of noise on every pixel."""
    return (WINDOW.astype(np.int32) + rng.integers(-1, 2, SHAPE)).astype(np.uint16)


def test_the_same_frame_with_fresh_stamps_stops_after_max_frozen_s() -> None:
    # finding 14: the same image re-sent with fresh stamps drove forever (20/20, 150/150)
    planner = Planner(config())
    stamps = [10.0 + i / 30 for i in range(30)]  # 30 fps for 1 s
    cmds = [planner.step(WINDOW, RGB, stamp_s=s) for s in stamps]
    # Frames 0..15 span 0.5 s (15 / 30 s): still driving; frame 16 is 0.533 s of one picture.
    assert all(c.source is Source.DEPTH for c in cmds[:16])
    frozen = cmds[16:]
    assert all(c.is_stop and c.source is Source.STOP for c in frozen)
    assert frozen[0].reason == "frozen camera: the same frame for 0.53 s (planner.max_frozen_s 0.5)"
    # A live picture again: it drives at once.
    assert planner.step(noisy(np.random.default_rng(0)), RGB, 11.0).source is Source.DEPTH


def test_a_live_camera_never_looks_frozen() -> None:
    rng = np.random.default_rng(1)
    planner = Planner(config())
    cmds = [planner.step(noisy(rng), RGB, stamp_s=i / 30) for i in range(60)]
    assert all(c.source is Source.DEPTH for c in cmds)


def test_blank_depth_with_a_live_colour_stream_is_not_frozen() -> None:
    # A covered lens or full sun gives all-zero depth every frame; the colour stream still moves
    # and the CNN backup drives on it (review finding 6: that is the design).
    class Centre:
        labels = LABELS

        def predict(self, rgb: np.ndarray) -> np.ndarray:
            return np.array([0.0, 1.0, 0.0])

    rng = np.random.default_rng(2)
    planner = Planner(config(), Centre())
    blank = np.zeros(SHAPE, np.uint16)
    for i in range(40):
        rgb = rng.integers(0, 256, (*SHAPE, 3), dtype=np.uint8)
        assert planner.step(blank, rgb, stamp_s=i / 30).source is Source.CNN
    # ... but the colour stream freezing too is a frozen camera.
    # (the last live pair came at 39 / 30 s; its picture is 0.5 s old at 54 / 30 s)
    cmds = [planner.step(blank, rgb, stamp_s=(40 + i) / 30) for i in range(20)]
    assert cmds[14].source is Source.CNN and cmds[15].reason.startswith("frozen camera:")


def test_a_stuck_stamp_stops_after_max_frozen_s_of_wall_time() -> None:
    planner = Planner(config(max_frozen_s=0.05))
    rng = np.random.default_rng(3)
    assert planner.step(noisy(rng), RGB, stamp_s=5.0).source is Source.DEPTH
    time.sleep(0.08)
    cmd = planner.step(noisy(rng), RGB, stamp_s=5.0)  # a new picture, but the same stamp
    assert cmd.is_stop
    assert cmd.reason.startswith("frozen camera: the stamp stuck at 5.000 s for 0.")
    assert cmd.reason.endswith(" s (planner.max_frozen_s 0.05)")
    assert planner.step(noisy(rng), RGB, stamp_s=5.1).source is Source.DEPTH


def test_zero_switches_it_off_and_reset_forgets() -> None:
    off = Planner(config(max_frozen_s=0.0))
    assert all(off.step(WINDOW, RGB, i / 10).source is Source.DEPTH for i in range(30))
    planner = Planner(config())
    for i in range(6):
        planner.step(WINDOW, RGB, i / 10)
    assert planner.step(WINDOW, RGB, 0.6).reason.startswith("frozen camera: the same frame")
    planner.reset()
    assert planner.step(WINDOW, RGB, 0.7).source is Source.DEPTH


def test_the_check_on_its_own() -> None:
    check = FrozenCamera(0.5)
    a = np.zeros((16, 16), np.uint16)
    b = a.copy()
    b[8, 8] = 1  # the sample grid of a 16 x 16 frame is every pixel
    assert check.check(a, None, 0.0, 100.0) is None
    assert check.check(a, None, 0.5, 100.0) is None  # 0.5 s: not yet more than the limit
    assert check.check(a, None, 0.6, 100.0) == (
        "frozen camera: the same frame for 0.60 s (planner.max_frozen_s 0.5)"
    )
    assert check.check(b, None, 0.7, 100.0) is None  # a change restarts the clock
    assert check.check(b, None, 0.4, 100.0) is None  # a stamp going back restarts it too
    assert check.check(b, None, 0.9, 100.0) is None
    # The same stamp: measured on the wall clock (here 100.0 -> 100.6 s).
    assert check.check(a, None, 0.9, 100.6) == (
        "frozen camera: the stamp stuck at 0.900 s for 0.60 s (planner.max_frozen_s 0.5)"
    )
    assert check.check(a, np.zeros((16, 16, 3), np.uint8), 1.0, 100.7) is None  # RGB appeared


@pytest.mark.parametrize(
    ("shape", "on_grid", "off_grid"),
    [
        # 16 whole rows: every ceil(H / 16)-th row, starting half a step in.
        ((16, 16), (8, 8), None),  # every pixel
        ((120, 160), (60, 159), (61, 80)),  # every 8th row from 4
        ((480, 640), (255, 0), (0, 0)),  # every 30th row from 15
        ((3072, 4096), (1632, 4095), (1633, 0)),  # every 192nd row from 96
    ],
)
def test_the_sample_grid(
    shape: tuple[int, int], on_grid: tuple[int, int], off_grid: tuple[int, int] | None
) -> None:
    frame = np.zeros(shape, np.uint16)
    for pixel, seen in ((on_grid, True), (off_grid, False)):
        if pixel is None:
            continue
        check = FrozenCamera(0.5)
        check.check(frame, None, 0.0, 0.0)
        changed = frame.copy()
        changed[pixel] = 1
        assert (check.check(changed, None, 1.0, 0.0) is None) == seen
