"""The CNN backup's memory: heading and lane offset dead-reckoned on the planner's commands,
the bearing blended in, the steering law within its limit (hand-worked values)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.core.backup import MAX_GAP_S, LaneMemory, adjacent_mass, row_gate
from vinenav.core.settings import CnnControlConfig
from vinenav.core.types import Command, Source

CNN = CnnControlConfig()  # gain 1.2 rad/s per rad, filter 0.3, 0.8 rad/s per m, 10 s


def depth_command(heading_rad: float | None, lateral_m: float | None) -> Command:
    return Command(
        0.4, 0.2, Source.DEPTH, "window found", heading_rad=heading_rad, lateral_m=lateral_m
    )


def remembered(stamp_s: float = 0.0) -> LaneMemory:
    """The depth layer saw the row end 0.1 rad left (the robot points 0.1 rad right of the
    row) and the robot 0.2 m left of the lane centre, and sent 0.4 m/s, 0.2 rad/s."""
    mem = LaneMemory()
    mem.advance(stamp_s)
    mem.observe(depth_command(0.1, 0.2))
    return mem


def test_dead_reckoning_on_the_commands() -> None:
    mem = remembered()
    assert (mem.heading_rad, mem.lateral_m) == (-0.1, 0.2)
    mem.advance(0.5)
    # Turned 0.2 x 0.5 = 0.1 rad: heading 0; offset + 0.4 x sin(-0.05) x 0.5 (mid-step heading).
    assert mem.heading_rad == pytest.approx(0.0, abs=1e-12)
    assert mem.lateral_m == pytest.approx(0.2 + 0.2 * math.sin(-0.05))  # 0.190004
    assert mem.lateral_weight(10.0) == pytest.approx(math.exp(-0.05))


def test_the_steering_law_by_hand() -> None:
    mem = remembered()
    mem.advance(0.5)
    mem.observe(Command(0.4, 0.0, Source.CNN, "cnn"))
    steer = mem.steer(0.2, CNN)  # the network: the row 0.2 rad left
    # heading 0 + 0.3 x (-0.2 - 0) = -0.06; w = 1.2 x 0.06 - 0.8 x exp(-0.05) x 0.190004
    assert steer.heading_rad == pytest.approx(-0.06)
    lateral = 0.2 + 0.2 * math.sin(-0.05)
    assert steer.lateral_m == pytest.approx(lateral)
    assert steer.angular_rad_s == pytest.approx(0.072 - 0.8 * math.exp(-0.05) * lateral)
    assert steer.angular_rad_s == pytest.approx(-0.0726, abs=1e-4)
    assert mem.heading_rad == pytest.approx(-0.06)  # the blend is the new state


def test_without_memory_the_raw_bearing_steers() -> None:
    steer = LaneMemory().steer(0.2, CNN)
    assert (steer.heading_rad, steer.lateral_m, steer.lateral_weight) == (-0.2, None, 0.0)
    assert steer.angular_rad_s == pytest.approx(0.24)


def test_the_angular_limit_and_the_switches() -> None:
    mem = remembered()
    limited = dataclasses.replace(CNN, max_angular_rad_s=0.05)
    # heading -0.1 + 0.3 x (-0.6 + 0.1) = -0.25: 1.2 x 0.25 - 0.8 x 0.2 = 0.14, limited to 0.05.
    assert mem.steer(0.6, limited).angular_rad_s == 0.05
    raw = dataclasses.replace(CNN, bearing_filter=1.0, lateral_gain_rad_s_per_m=0.0)
    steer = remembered().steer(0.3, raw)
    assert steer.heading_rad == -0.3 and steer.angular_rad_s == pytest.approx(0.36)


def test_the_memory_ends_with_a_gap_a_reset_or_age() -> None:
    mem = remembered()
    mem.advance(MAX_GAP_S + 0.01)  # a pause: the robot may have been moved
    assert (mem.heading_rad, mem.lateral_m) == (None, None)
    mem = remembered()
    mem.advance(-0.1)  # time went back
    assert mem.heading_rad is None
    mem = remembered()
    mem.reset()
    assert (mem.heading_rad, mem.lateral_m, mem.stamp_s) == (None, None, None)
    # Stopped (nothing moves), 0.5 s a frame: the weight exp(-t / 10) falls under 0.05 at
    # t = 10 ln 20 = 29.96 s, and the offset is gone.
    mem = remembered()
    mem.observe(Command.stop("no valid depth"))
    for i in range(1, 60):
        mem.advance(0.5 * i)
    assert mem.lateral_weight(10.0) == pytest.approx(math.exp(-2.95))
    mem.advance(30.0)
    assert mem.lateral_weight(10.0) == 0.0 and mem.lateral_m is None
    assert mem.heading_rad == -0.1  # the heading stays: the bearing corrects it each frame


def test_only_depth_commands_reset_the_state() -> None:
    mem = remembered()
    mem.advance(0.1)
    mem.observe(Command(0.4, 0.0, Source.CNN, "cnn", heading_rad=0.5, lateral_m=-1.0))
    assert mem.heading_rad == pytest.approx(-0.08) and mem.lateral_m != -1.0
    mem.observe(depth_command(None, None))  # a depth frame without a lane keeps the old offset
    assert mem.lateral_m == pytest.approx(0.2 + 0.04 * math.sin(-0.09))


@settings(max_examples=300, deadline=None)
@given(
    st.builds(
        CnnControlConfig,
        bearing_gain_rad_s_per_rad=st.floats(0.0, 10.0),
        bearing_filter=st.floats(0.0, 1.0, exclude_min=True),
        lateral_gain_rad_s_per_m=st.floats(0.0, 10.0),
        lateral_memory_s=st.floats(0.0, 600.0, exclude_min=True),
        max_angular_rad_s=st.floats(0.0, 4.0),
    ),
    st.lists(
        st.tuples(
            st.floats(0.0, 2.0),  # time step
            st.sampled_from(["depth", "cnn", "stop"]),
            st.floats(allow_nan=True, allow_infinity=True),  # bearing / depth heading
            st.floats(allow_nan=True, allow_infinity=True),  # depth lateral offset
            st.floats(0.0, 2.0),  # the command's linear
            st.floats(-4.0, 4.0),  # and angular velocity
        ),
        max_size=12,
    ),
)
def test_the_backup_stays_within_its_limit_whatever_it_is_fed(
    cnn: CnnControlConfig, stream: list[tuple[float, str, float, float, float, float]]
) -> None:
    mem = LaneMemory()
    stamp = 0.0
    for dt, kind, angle, lateral, lin, ang in stream:
        stamp += dt
        mem.advance(stamp)
        if kind == "cnn":
            steer = mem.steer(angle, cnn)
            assert math.isfinite(steer.angular_rad_s)
            assert abs(steer.angular_rad_s) <= cnn.max_angular_rad_s
            assert abs(steer.heading_rad) <= math.pi / 2
            assert 0.0 <= steer.lateral_weight <= 1.0
            mem.observe(Command(lin, steer.angular_rad_s, Source.CNN, "cnn"))
        elif kind == "depth":
            mem.observe(Command(lin, ang, Source.DEPTH, "d", heading_rad=angle, lateral_m=lateral))
        else:
            mem.observe(Command.stop("stop"))
        assert mem.heading_rad is None or abs(mem.heading_rad) <= math.pi / 2
        assert mem.lateral_m is None or np.isfinite(mem.lateral_m)


def test_the_cue_reads_the_colour_frame_at_its_own_size() -> None:
    # Intrinsics given for 640 x 480 with a 320 x 240 frame pair (a scaled stream): the cue's
    # bearing is the one at the frame's size (before, cx = 319.5 on a 320-wide frame put a
    # row straight ahead 40 deg to the left).
    from vinenav.core.camera import Intrinsics
    from vinenav.core.planner import Planner
    from vinenav.core.settings import VinenavConfig
    from vinenav.datasets.proxy import ProxyScene, render

    base = VinenavConfig()
    config = dataclasses.replace(
        base,
        planner=dataclasses.replace(base.planner, mode="cnn", max_frozen_s=0.0),
        cnn=dataclasses.replace(base.cnn, cue="alone", bearing_filter=1.0),
    )
    small = Intrinsics(width=320, height=240, fx=184.75, fy=184.75, cx=159.5, cy=119.5)
    large = Intrinsics(width=640, height=480, fx=369.5, fy=369.5, cx=319.0, cy=239.0)
    depth = np.zeros((240, 320), np.uint16)
    rgb = render(ProxyScene(yaw_deg=30.0, hfov_deg=82.0, seed=5), (240, 320))
    at_size = Planner(config, None).plan(depth, rgb, stamp_s=0.0, intrinsics=small)
    given_large = Planner(config, None).plan(depth, rgb, stamp_s=0.0, intrinsics=large)
    assert at_size.source is Source.CNN and given_large.source is Source.CNN
    assert given_large.reason == at_size.reason
    assert given_large.angular_rad_s == pytest.approx(at_size.angular_rad_s, abs=1e-9)


# --- the row gate: is this a row at all, apart from which class --------------------------
def test_the_adjacent_mass_by_hand() -> None:
    # A view at the centre/left boundary (seen in the simulator at a start 7.8 deg off).
    assert adjacent_mass([0.39, 0.54, 0.07]) == pytest.approx(0.93)
    assert adjacent_mass([1 / 3, 1 / 3, 1 / 3]) == pytest.approx(2 / 3)  # no row: uniform
    assert adjacent_mass([0.5, 0.0, 0.5]) == pytest.approx(0.5)  # both sides: the least
    assert adjacent_mass([0.0, 0.0, 1.0]) == 1.0


def test_the_gate_by_hand() -> None:
    adjacent = dataclasses.replace(CNN, gate="adjacent", min_adjacent_mass=0.85)
    boundary = [0.39, 0.54, 0.07]
    gate = row_gate(boundary, adjacent, proportional=True)
    assert gate.passed and gate.kind == "row"
    assert (gate.value, gate.threshold) == (pytest.approx(0.93), 0.85)
    # The row end in view: centre 0.55, the sides alike: 0.55 + 0.25 = 0.80 < 0.85.
    end = row_gate([0.2, 0.55, 0.25], adjacent, proportional=True)
    assert not end.passed and end.value == pytest.approx(0.80)
    # The class commands need the class itself: the top class against min_confidence.
    classes = row_gate(boundary, adjacent, proportional=False)
    assert not classes.passed and classes.kind == "top"
    assert (classes.value, classes.threshold) == (0.54, 0.6)
    top = dataclasses.replace(CNN, gate="top")
    assert row_gate(boundary, top, proportional=True) == classes
    assert row_gate([0.1, 0.6, 0.3], top, proportional=True).passed  # 0.6 reaches 0.6


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3).filter(lambda v: sum(v) > 1e-6))
def test_the_adjacent_mass_is_bounded_and_mirror_symmetric(raw: list[float]) -> None:
    p = [v / sum(raw) for v in raw]
    mass = adjacent_mass(p)
    assert 0.5 - 1e-12 <= mass <= 1.0 + 1e-12
    assert mass >= max(p) - 1e-12  # a frame the top gate passes at t passes this one at t
    assert adjacent_mass(p[::-1]) == pytest.approx(mass)


# --- the hold: a row followed a moment ago does not vanish in one frame -------------------
HOLD = dataclasses.replace(CNN, hold_s=3.0, lateral_gain_rad_s_per_m=0.0)


def test_the_hold_steers_on_the_carried_heading_for_hold_s() -> None:
    mem = LaneMemory()
    mem.advance(0.0)
    assert mem.hold(HOLD) is None  # no row frame yet
    mem.steer(0.1, HOLD)  # the row 0.1 rad left: heading -0.1 (raw, no state before)
    mem.observe(Command(0.4, 0.12, Source.CNN, "cnn"))
    mem.advance(0.5)  # turned 0.12 x 0.5 = 0.06 rad: heading -0.04
    held = mem.hold(HOLD)
    assert held is not None and mem.held_s() == pytest.approx(0.5)
    assert held.heading_rad == pytest.approx(-0.04)
    assert held.angular_rad_s == pytest.approx(1.2 * 0.04)  # the law, no new bearing
    assert mem.heading_rad == pytest.approx(-0.04)  # holding blends nothing in
    for stamp in (1.0, 1.5, 2.0, 2.5, 3.0):  # frames at 2 Hz, each one held
        mem.observe(Command(0.4, 0.0, Source.CNN, "held"))
        mem.advance(stamp)
    assert mem.hold(HOLD) is not None  # 3.0 s: still within
    mem.advance(3.1)
    assert mem.hold(HOLD) is None  # 3.1 s after the last row frame: a stop
    assert mem.hold(dataclasses.replace(HOLD, hold_s=0.0)) is None


def test_a_depth_command_is_a_row_frame_and_a_gap_ends_the_hold() -> None:
    mem = remembered(stamp_s=10.0)  # a depth command at 10 s
    mem.advance(11.0)
    assert mem.held_s() == pytest.approx(1.0)
    held = mem.hold(dataclasses.replace(CNN, hold_s=3.0))
    assert held is not None and held.lateral_m is not None  # the offset steers too
    mem.advance(11.0 + MAX_GAP_S + 0.1)  # a pause: nothing carried over it
    assert mem.held_s() is None and mem.hold(HOLD) is None
    mem = remembered()
    mem.reset()
    assert mem.row_stamp_s is None
