"""Row-end detection: where rendered canopy walls end, the hysteresis, one event per row."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.config import ConfigError, from_mapping
from vinenav.core.camera import CameraConfig, CameraMount, Intrinsics
from vinenav.core.planner import Planner, window_record
from vinenav.core.rowend import (
    CONTINUES,
    NOT_SEEN,
    RESTART_FRAMES,
    ROW_END_STOP,
    RowEndTracker,
    RunOut,
    WallSight,
    measure_walls,
)
from vinenav.core.settings import RowEndConfig, VinenavConfig
from vinenav.core.types import Command, RowEnd, Source
from vinenav.synthetic.scenes import RowScene, render

INTR = CameraConfig().color
CFG = RowEndConfig()
# RowScene: the camera 0.5 m high, level; the walls' inner faces 0.95 m either side, 2 m
# high, ending row_end_m ahead of the camera. The camera sits 0.2 m ahead of the base
# footprint centre (CameraMount.forward_m), so the walls end row_end_m + 0.2 m ahead.
MOUNT = CameraMount(height_m=0.5)
FORWARD_M = 0.2
#: A mirror-symmetric camera: cx = (width - 1) / 2, and the default every-6th-column
#: sampling (columns 3, 9, ..., 597) maps onto itself under u -> 600 - u.
SYMMETRIC = Intrinsics(width=601, height=480, fx=400.0, fy=400.0, cx=300.0, cy=240.0)


def sight(scene: RowScene, intr: Intrinsics = INTR, seed: int = 0) -> WallSight:
    depth, _ = render(scene, intr, seed)
    return measure_walls(depth, CFG, intr, MOUNT)


@pytest.mark.parametrize("row_end_m", [2.5, 3.0, 4.0, 5.0, 5.5])
def test_walls_ending_at_a_known_distance(row_end_m: float) -> None:
    # The last canopy is row_end_m + 0.2 m ahead of the base; the estimate is the 95th
    # percentile of the last metre of wall points on a 6-pixel grid: at most a grid step
    # short of it. A wall 0.95 m out at depth z lies at kx = 0.95 / z, so 6 columns apart
    # are dz = z^2 * 6 / (fx * 0.95) apart (0.16 m at 4 m, 0.31 m at 5.5 m).
    got = sight(RowScene(row_end_m=row_end_m))
    assert not got.continues
    assert got.end_m is not None
    step_m = row_end_m**2 * 6 / (INTR.fx * 0.95)
    assert got.end_m >= row_end_m + FORWARD_M - step_m
    assert got.end_m <= row_end_m + FORWARD_M + 1e-9  # nothing is seen beyond the end


def test_noise_speckle_and_holes_move_the_end_little() -> None:
    # D435i-like noise (2 % at 2 m), 2 % random readings anywhere in range, canopy holes
    # short of the end: still within a quarter metre.
    scene = RowScene(row_end_m=4.0, noise_k=0.01, speckle_fraction=0.02, holes=4)
    for seed in range(5):
        got = sight(scene, seed=seed)
        assert got.end_m is not None
        assert got.end_m == pytest.approx(4.2, abs=0.25)


def test_walls_beyond_the_range_continue_and_none_seen_is_none() -> None:
    assert sight(RowScene(row_end_m=20.0)) == CONTINUES
    # Walls ending 6.5 m ahead of the base end within a gap (1 m) of the 7 m range: they
    # may go on just beyond it, so they continue too.
    assert sight(RowScene(row_end_m=6.4)) == CONTINUES
    # Walls ending 0.5 m ahead: out of view (the 69 deg lens sees the 0.95 m walls from
    # 1.8 m on); only ground, which is below the 0.5 m band.
    assert sight(RowScene(row_end_m=0.5)) == NOT_SEEN
    assert not NOT_SEEN.seen and CONTINUES.seen


def test_a_hole_shorter_than_the_gap_is_not_the_end() -> None:
    # Both inner walls open from 2.5 to 3.2 m (0.7 m < max_gap_m 1 m), whole height, and
    # the outer rows are far enough out of view there: the walls go on to 5 m.
    holes = tuple((side, 2.5, 3.2, 0.0, 2.0) for side in (-1.0, 1.0))
    got = sight(RowScene(row_end_m=5.0, hole_boxes=holes, row_spacing_m=2.5))
    assert got.end_m == pytest.approx(5.2, abs=0.1)
    # A 1.5 m opening in both walls ends them where it starts (the outer rows, 3.45 m out,
    # are seen from 6.6 m on only).
    holes = tuple((side, 2.5, 4.0, 0.0, 2.0) for side in (-1.0, 1.0))
    got = sight(RowScene(row_end_m=5.0, hole_boxes=holes))
    assert got.end_m == pytest.approx(2.7, abs=0.1)


def test_one_wall_ending_is_not_the_row_end_while_the_other_continues() -> None:
    # Turned 20 deg left, the right wall runs out of the view at ~2.6 m; the left one
    # continues beyond the range.
    assert sight(RowScene(row_end_m=20.0, yaw_deg=20.0)) == CONTINUES


@settings(max_examples=30, deadline=None)
@given(
    row_end_m=st.floats(1.0, 12.0),
    offset_m=st.floats(-0.4, 0.4),
    yaw_deg=st.floats(-12.0, 12.0),
    pitch_deg=st.floats(-8.0, 8.0),
    holes=st.integers(0, 4),
    noise_k=st.floats(0.0, 0.01),
    speckle=st.floats(0.0, 0.02),
    seed=st.integers(0, 2**16),
)
def test_a_mirrored_frame_gives_the_same_row_end(
    row_end_m: float,
    offset_m: float,
    yaw_deg: float,
    pitch_deg: float,
    holes: int,
    noise_k: float,
    speckle: float,
    seed: int,
) -> None:
    scene = RowScene(
        row_end_m=row_end_m,
        lateral_offset_m=offset_m,
        yaw_deg=yaw_deg,
        pitch_deg=pitch_deg,
        holes=holes,
        noise_k=noise_k,
        speckle_fraction=speckle,
    )
    depth, _ = render(scene, SYMMETRIC, seed)
    # RowScene's pitch is positive down, CameraMount's positive up.
    mount = CameraMount(height_m=0.5, pitch_deg=-pitch_deg)
    got = measure_walls(depth, CFG, SYMMETRIC, mount)
    assert measure_walls(np.fliplr(depth), CFG, SYMMETRIC, mount) == got
    # The mirrored scene itself (offset and yaw negated, no noise): the same end.
    clean = scene.with_(holes=0, noise_k=0.0, speckle_fraction=0.0)
    plain = measure_walls(render(clean, SYMMETRIC)[0], CFG, SYMMETRIC, mount)
    mirror = clean.with_(lateral_offset_m=-offset_m, yaw_deg=-yaw_deg)
    mirrored = measure_walls(render(mirror, SYMMETRIC)[0], CFG, SYMMETRIC, mount)
    assert mirrored.continues == plain.continues
    assert (mirrored.end_m is None) == (plain.end_m is None)
    if plain.end_m is not None and mirrored.end_m is not None:
        assert mirrored.end_m == pytest.approx(plain.end_m, abs=0.02)


def _states(tracker: RowEndTracker, sights: list[WallSight]) -> list[RowEnd]:
    return [tracker.observe(s) for s in sights]


def test_one_event_per_row_and_re_armed_by_the_next_row() -> None:
    tracker = RowEndTracker(CFG)  # trigger 4 m, release 5 m, 3 frames
    approach = [CONTINUES] * 4 + [WallSight(d, False) for d in (5.8, 5.0, 4.4, 3.9, 3.6, 3.3)]
    past = [WallSight(d, False) for d in (3.0, 2.6, 2.2)] + [NOT_SEEN] * 6  # the headland
    # The next row: walls continuing twice, lost once (turning in), then three times.
    entry = [CONTINUES, CONTINUES, NOT_SEEN, CONTINUES, CONTINUES, CONTINUES]
    states = _states(tracker, approach + past + entry + approach)
    events = [i for i, s in enumerate(states) if s.event]
    # 3.9, 3.6, 3.3 are the first three frames within 4 m: the third (the approach's last)
    # declares the row end; the walls continuing on the entry's last three frames re-arm.
    rearmed = len(approach) + len(past) + len(entry) - 1
    assert events == [9, rearmed + len(approach)]
    assert [s.ending for s in states[:9]] == [False] * 9
    assert all(s.ending for s in states[9:rearmed])
    assert not states[rearmed].ending
    assert states[9].distance_m == 3.3 and states[9].rows == 1
    assert states[-1].rows == 2 and states[-1].ending
    assert tracker.state == RowEnd(3.3, True, False, 2)  # the state without its event


def test_a_short_dip_below_the_trigger_declares_nothing() -> None:
    tracker = RowEndTracker(CFG)
    # Two frames within 4 m between continuing walls (a gap in the canopy, noise).
    sights = [CONTINUES, WallSight(3.5, False), WallSight(3.8, False), CONTINUES] * 3
    assert not any(s.event or s.ending for s in _states(tracker, sights))
    # Ending frames far beyond the trigger do not either.
    assert not any(s.ending for s in _states(tracker, [WallSight(4.5, False)] * 10))


def test_the_row_end_stays_declared_until_the_walls_are_seen_continuing() -> None:
    tracker = RowEndTracker(RowEndConfig(min_frames=1))
    assert tracker.observe(WallSight(3.0, False)).event
    # Ends within release_m, nothing seen: still the same row end, no second event.
    for s in [WallSight(4.9, False), NOT_SEEN, WallSight(2.0, False), WallSight(3.0, False)]:
        state = tracker.observe(s)
        assert state.ending and not state.event and state.rows == 1
    assert not tracker.observe(WallSight(5.5, False)).ending  # beyond release_m: re-armed
    assert tracker.observe(WallSight(3.0, False)).rows == 2
    tracker.reset()
    assert tracker.state == RowEnd(None, False, False, 0)


def _planner(**row_end: object) -> Planner:
    cfg = from_mapping(
        VinenavConfig,
        {
            "camera": {"mount": {"height_m": 0.5}, "mount_estimate": {"enabled": False}},
            "planner": {"mode": "depth", "max_frozen_s": 0.0},
            "row_end": row_end,
        },
    )
    return Planner(cfg)


def test_the_planner_fires_once_per_rendered_row_and_reset_clears_it() -> None:
    planner = _planner()
    # Driving down a row at 0.25 m per frame, to 1 m from its end, then the next row.
    ends = [*np.arange(10.0, 0.9, -0.25), 20.0, 20.0, 20.0, 20.0, *np.arange(10.0, 0.9, -0.25)]
    states = []
    for i, end in enumerate(ends):
        depth, _ = render(RowScene(row_end_m=float(end), noise_k=0.005), INTR, i)
        cmd = planner.plan(depth, stamp_s=0.1 * i)
        assert cmd.row_end is not None
        states.append(cmd.row_end)
    events = [float(ends[i]) for i, s in enumerate(states) if s.event]
    # Declared on the third frame whose end (end + 0.2 m, a little less measured) is
    # within 4 m: ends 3.75, 3.5, 3.25 m ahead of the camera.
    assert events == [3.25, 3.25]
    assert states[-1].rows == 2
    planner.reset()
    depth, _ = render(RowScene(row_end_m=3.0), INTR)
    assert planner.plan(depth, stamp_s=100.0).row_end == RowEnd(
        pytest.approx(3.2, abs=0.1),  # type: ignore[arg-type]
        False,
        False,
        0,
    )


def test_off_means_no_row_end() -> None:
    depth, _ = render(RowScene(row_end_m=3.0), INTR)
    assert _planner(enabled=False).plan(depth, stamp_s=0.0).row_end is None


def test_lateral_offset_and_heading_error_follow_rep_103() -> None:
    planner = _planner()
    # The camera 0.2 m right of the lane centre: the robot is 0.2 m right (REP 103: -0.2).
    depth, _ = render(RowScene(lateral_offset_m=0.2, beyond="far", sky="far"), INTR)
    cmd = planner.plan_still(depth, INTR)
    assert cmd.lateral_m == pytest.approx(-0.2, abs=0.03)
    # Turned 5 deg left: the row end lies right of the image centre (d > 0), so the heading
    # error towards it is negative (turning right reduces it).
    depth, _ = render(RowScene(yaw_deg=5.0, beyond="far", sky="far"), INTR)
    cmd = planner.plan_still(depth, INTR)
    assert cmd.d_px is not None and cmd.d_px > 0
    assert cmd.heading_rad == -math.atan(cmd.d_px / INTR.fx)
    assert cmd.heading_rad == pytest.approx(-math.radians(5.0), abs=math.radians(1.5))
    record = window_record("f.png", cmd)
    assert record["heading_rad"] == round(cmd.heading_rad, 4)
    assert record["row_end"] == {"distance_m": None, "ending": False, "event": False, "rows": 0}


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            {"trigger_m": 5.0, "release_m": 4.0},
            r"^row_end\.trigger_m: 5\.0 must be below release_m \(4\.0\)$",
        ),
        (
            {"release_m": 8.0},
            r"^row_end\.release_m: 8\.0 must not exceed max_range_m \(7\.0\): walls beyond",
        ),
        (
            {"min_range_m": 6.0, "max_range_m": 5.5},
            r"^row_end\.min_range_m: 6\.0 must be below max_range_m \(5\.5\)$",
        ),
        (
            {"min_height_m": 2.5, "max_height_m": 2.0},
            r"^row_end\.min_height_m: 2\.5 must be below max_height_m \(2\.0\)$",
        ),
        (
            {"max_wall_start_m": 0.8},
            r"^row_end\.min_range_m: 1\.0 must be below max_wall_start_m \(0\.8\)$",
        ),
        ({"min_frames": 0}, r"^row_end\.min_frames: 0 is below the minimum"),
        ({"max_range_m": 25.0}, r"^row_end\.max_range_m: 25\.0 is above the maximum"),
        ({"agree_fraction": 0.0}, r"^row_end\.agree_fraction: 0\.0 "),
    ],
)
def test_bad_row_end_config_names_the_key(data: dict[str, float], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        from_mapping(VinenavConfig, {"row_end": data})


# --- evidence that is no evidence: washout and objects in the lane -------------------------
def _washed(depth: np.ndarray) -> np.ndarray:
    """The simulator's region washout: depth lost over the upper 80 % of the rows and the
    central columns (20-85 % of the width): the walls' far parts vanish, the near remain."""
    out = depth.copy()
    h, w = out.shape
    out[: int(0.8 * h), int(0.2 * w) : int(0.85 * w)] = 0
    return out


def test_a_washed_out_frame_is_no_evidence_of_the_row_end() -> None:
    clear, _ = render(RowScene(row_end_m=20.0), INTR)
    washed = _washed(clear)
    # Alone, the washed frame looks like walls ending within the trigger distance: the
    # near walls survive at the image sides, the far ones (near the centre) are gone.
    alone = measure_walls(washed, CFG, INTR, MOUNT)
    assert alone.end_m is not None and alone.end_m <= CFG.trigger_m and not alone.hidden
    assert measure_walls(clear, CFG, INTR, MOUNT) == CONTINUES
    # ... but it reads far less often than the frames before it.
    clear_share = measure_walls(clear, CFG, INTR, MOUNT).valid_share
    assert alone.valid_share < clear_share - CFG.washout_drop
    tracker = RowEndTracker(CFG)
    frames = [clear] * 5 + [washed] * 10 + [clear] * 3
    states = [tracker.update(f, INTR, MOUNT) for f in frames]
    assert not any(s.event or s.ending for s in states)
    assert tracker.hidden_frames == 10
    assert all(s.distance_m is None for s in states[5:15])
    # Without the washout test the same frames declare a row end 16 m too early.
    off = RowEndTracker(RowEndConfig(washout_drop=1.0))
    assert [off.update(f, INTR, MOUNT).event for f in frames].index(True) == 7


def test_hidden_frames_hold_the_run_not_break_it() -> None:
    tracker = RowEndTracker(CFG)  # 3 frames in a row within 4 m
    near, hidden = WallSight(3.5, False), WallSight(None, False, "an object")
    states = _states(tracker, [near, near, hidden, hidden, near])
    assert [s.event for s in states] == [False, False, False, False, True]
    assert states[2] == RowEnd(None, False, False, 0)
    # A frame that sees no walls at all is a view (the open headland), and breaks the run.
    tracker.reset()
    assert not any(s.event for s in _states(tracker, [near, near, NOT_SEEN, near, near]))
    # Once declared, hidden frames do not re-arm it either.
    tracker.reset()
    states = _states(tracker, [near] * 3 + [CONTINUES, CONTINUES, hidden, CONTINUES])
    assert [s.ending for s in states] == [False, False, True, True, True, True, False]


def test_the_washout_baseline_restarts_when_the_scene_itself_changed() -> None:
    tracker = RowEndTracker(CFG)  # low for 60 frames in a row is the scene
    for _ in range(5):
        assert not tracker.washed_out(0.6)
    assert all(tracker.washed_out(0.1) for _ in range(59))
    assert not tracker.washed_out(0.1)  # the 60th: the baseline starts again from it
    # Judged again from three trusted frames on: median 0.3, so 0.09 is washed, 0.11 not.
    assert RESTART_FRAMES == 60
    assert not tracker.washed_out(0.3) and not tracker.washed_out(0.3)
    assert tracker.washed_out(0.09) and not tracker.washed_out(0.11)
    # Too few trusted frames to judge by: trusted.
    tracker.reset()
    assert not tracker.washed_out(0.6) and not tracker.washed_out(0.6)
    assert not tracker.washed_out(0.0)


@pytest.mark.parametrize("distance_m", [0.9, 1.2])
def test_a_person_close_ahead_hides_the_walls(distance_m: float) -> None:
    # A 0.5 m wide, 1.7 m tall box in the lane centre hides the walls beyond about 4 times
    # its distance (0.95 m walls / its 0.25 m half width): they seem to end within 4-5 m.
    depth, _ = render(RowScene(row_end_m=20.0, obstacle_m=(0.0, distance_m, 0.5, 1.7)), INTR)
    blind = measure_walls(depth, RowEndConfig(occluder_range_m=0.0), INTR, MOUNT)
    assert blind.end_m is not None and blind.end_m < 5.0
    got = measure_walls(depth, CFG, INTR, MOUNT)
    assert got == WallSight(None, False, "an object in the lane hides the walls")
    assert not got.seen


def test_a_person_farther_ahead_leaves_the_walls_in_view() -> None:
    # At 2.5 m it hides the walls beyond ~10 m only: they are seen running on.
    depth, _ = render(RowScene(row_end_m=20.0, obstacle_m=(0.0, 2.5, 0.5, 1.7)), INTR)
    assert measure_walls(depth, CFG, INTR, MOUNT) == CONTINUES
    # Walls really ending 3 m ahead with nothing in the lane: an end, not hidden.
    depth, _ = render(RowScene(row_end_m=3.0), INTR)
    assert measure_walls(depth, CFG, INTR, MOUNT).end_m == pytest.approx(3.2, abs=0.1)


# --- the run-out past the row end (single-row mode) ------------------------------------------
def test_the_planner_drives_on_to_the_row_end_and_stops_there() -> None:
    planner = _planner()  # depth mode: no window = a stop, which the run-out replaces
    end_m = 8.0  # the walls' end ahead of the camera (the base centre is 0.2 m behind it)
    cmds = []
    for i in range(150):
        depth, _ = render(RowScene(row_end_m=end_m, noise_k=0.005), INTR, i)
        cmd = planner.plan(depth, stamp_s=0.1 * i)
        cmds.append(cmd)
        end_m -= cmd.linear_m_s * 0.1  # the robot drives what it is told
    run = [c for c in cmds if c.source is Source.ODOMETRY]
    assert run, "the window is lost ~2 m before the end: the run-out takes over"
    assert all(c.linear_m_s == 0.3 and c.angular_rad_s == 0.0 for c in run)
    assert all(c.reason.startswith("row end ") and "window too large" in c.reason for c in run)
    # It stopped with the row-end reason where the base centre meets the walls' end (the
    # estimate is within a grid step), and stays stopped.
    stops = [i for i, c in enumerate(cmds) if c.reason.startswith(ROW_END_STOP + ":")]
    assert stops and stops == list(range(stops[0], len(cmds)))
    assert end_m + FORWARD_M == pytest.approx(0.0, abs=0.25)


def _cmd(source: Source, linear: float = 0.5) -> Command:
    if source is Source.STOP:
        return Command.stop("window too large")
    if source is Source.OBSTACLE:
        return Command.stop("obstacle", source=Source.OBSTACLE)
    return Command(linear, 0.1, source, "window found")


def test_the_run_out_counts_down_what_was_sent_and_stops_for_good() -> None:
    run = RunOut(CFG)  # 0.3 m/s
    armed = RowEnd(None, False, False, 0)
    assert run.apply(_cmd(Source.STOP), armed, 0.0) == _cmd(Source.STOP)  # no row end yet
    run.sent(0.0, 0.0)
    # The event 1.0 m ahead (the frame before's estimate); the window still drives.
    depth = _cmd(Source.DEPTH)
    assert run.apply(depth, RowEnd(1.0, True, True, 1), 0.1) == depth
    assert run.left_m == pytest.approx(1.0)
    run.sent(0.5, 0.1)
    # 0.2 s at 0.5 m/s later the estimate says 0.95 m: the robot moved 0.1 m since.
    assert run.apply(depth, RowEnd(0.95, True, False, 1), 0.3) == depth
    assert run.left_m == pytest.approx(0.85)
    run.sent(0.5, 0.3)
    # Window lost and no estimate: dead reckoning, straight on at 0.3 m/s.
    got = run.apply(_cmd(Source.STOP), RowEnd(None, True, False, 1), 0.5)
    assert run.left_m == pytest.approx(0.75)
    assert (got.linear_m_s, got.angular_rad_s, got.source) == (0.3, 0.0, Source.ODOMETRY)
    assert got.reason == "row end 0.8 m ahead: straight on at 0.30 m/s (window too large)"
    run.sent(0.3, 0.5)
    # The obstacle stop is the obstacle stop.
    obstacle = _cmd(Source.OBSTACLE)
    assert run.apply(obstacle, RowEnd(None, True, False, 1), 1.5) is obstacle
    run.sent(0.0, 1.5)
    assert run.left_m == pytest.approx(0.45)
    run.apply(_cmd(Source.STOP), RowEnd(None, True, False, 1), 2.5)  # stood still since
    assert run.left_m == pytest.approx(0.45)
    run.sent(0.3, 2.5)
    # 2 s at 0.3 m/s: 0.15 m past the end.
    got = run.apply(_cmd(Source.STOP), RowEnd(None, True, False, 1), 4.5)
    assert run.left_m == pytest.approx(-0.15)
    assert got.is_stop and got.reason == "row end: the walls ended here (stopped after the run-out)"
    run.sent(0.0, 4.5)
    # Arrived: stopped with the reason, whatever the layers say, until the walls continue.
    for source in (Source.STOP, Source.DEPTH, Source.CNN):
        got = run.apply(_cmd(source), RowEnd(None, True, False, 1), 4.6)
        assert got.is_stop and got.reason.startswith(ROW_END_STOP + ": the walls ended")
    assert run.apply(depth, RowEnd(None, False, False, 1), 4.7) == depth
    assert run.left_m is None


def test_the_run_out_off_passes_every_command() -> None:
    run = RunOut(RowEndConfig(run_out=False))
    stop = _cmd(Source.STOP)
    assert run.apply(stop, RowEnd(0.0, True, True, 1), 0.0) == stop
    run = RunOut(CFG)
    run.enabled = False  # what the block follower does
    assert run.apply(stop, RowEnd(0.0, True, True, 1), 0.0) == stop


def test_canopy_that_starts_far_ahead_is_no_lane_wall() -> None:
    # Both walls missing up to 4.5 m (past the row end: what is seen is the headland's far
    # edge or the next block), then running on: no lane wall, so neither an end nor walls
    # that continue (which would re-arm the row end in the headland).
    holes = tuple((side, 0.0, 4.5, 0.0, 2.0) for side in (-1.0, 1.0))
    depth, _ = render(RowScene(row_end_m=20.0, hole_boxes=holes), INTR)
    assert measure_walls(depth, CFG, INTR, MOUNT) == NOT_SEEN
    assert measure_walls(depth, RowEndConfig(max_wall_start_m=7.0), INTR, MOUNT) == CONTINUES
