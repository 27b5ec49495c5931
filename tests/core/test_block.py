"""The block follower's state machine on hand-made frames (vinenav.synthetic.scenes) and
odometry integrated from its own commands: the row end, the exit, the turn, the entrance,
the next row; and every way it stops, with its reason."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vinenav.core.block import BlockFollower
from vinenav.core.camera import frame_intrinsics, scaled
from vinenav.core.planner import Planner
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import BlockPhase, Command, Source
from vinenav.synthetic.scenes import RowScene, render

ROW_END_X = 12.0  # the first row runs from x = 0 to 12 m; the second back, 2.5 m left
SPACING = 2.5
DT = 0.1


def config(**block: object) -> VinenavConfig:
    cfg = VinenavConfig()
    return replace(cfg, block=replace(cfg.block, **{"rows": 2, **block}))  # type: ignore[arg-type]


class World:
    """A two-row block seen through RowScene: frames agree with the robot's true pose."""

    def __init__(self, cfg: VinenavConfig) -> None:
        self.cfg = cfg
        self.intr = scaled(frame_intrinsics(cfg.camera), 160, 120)
        self.scene = RowScene(
            camera_height_m=cfg.camera.mount.height_m, row_spacing_m=SPACING, noise_k=0.01
        )
        self.x, self.y, self.yaw, self.t, self.i = 0.0, 0.0, 0.0, 0.0, 0
        self.obstacle = False
        self.blind = False  # the next row is not where the robot looks: open headland

    def frame(self) -> tuple[np.ndarray, np.ndarray]:
        fwd = self.cfg.camera.mount.forward_m
        back = math.cos(self.yaw) < 0  # heading back along the second row
        lane_y = SPACING if back else 0.0
        rel = self.yaw - (math.pi if back else 0.0)
        rel_yaw = math.atan2(math.sin(rel), math.cos(rel))
        left = (self.y - lane_y) * (-1.0 if back else 1.0)
        ahead = (self.x if back else ROW_END_X - self.x) - fwd
        inside = abs(rel_yaw) < math.radians(40) and abs(left) < 0.8 and not self.blind
        if back and self.x > ROW_END_X - 0.5:
            ahead = self.x  # facing the second row from the headland: its far end
        scene = self.scene.with_(
            row_end_m=max(0.25, ahead) if inside else 0.25,
            lateral_offset_m=-left if inside else 0.0,
            yaw_deg=math.degrees(rel_yaw) if inside else 0.0,
            obstacle_m=(0.0, 0.6, 0.6, 1.0) if self.obstacle else None,
        )
        self.i += 1
        return render(scene, self.intr, self.i)

    def move(self, v: float, w: float) -> None:
        if abs(w) < 1e-9:
            self.x += v * DT * math.cos(self.yaw)
            self.y += v * DT * math.sin(self.yaw)
        else:
            y1 = self.yaw + w * DT
            r = v / w
            self.x += r * (math.sin(y1) - math.sin(self.yaw))
            self.y -= r * (math.cos(y1) - math.cos(self.yaw))
            self.yaw = math.atan2(math.sin(y1), math.cos(y1))
        self.t += DT


def run(
    follower: BlockFollower,
    world: World,
    steps: int,
    until: BlockPhase | None = None,
) -> list[tuple[BlockPhase, str, float, float]]:
    """Drive ``steps`` frames (or until ``until`` is reached); (phase, reason, v, w)."""
    out = []
    for _ in range(steps):
        depth, rgb = world.frame()
        cmd = follower.step(depth, rgb, world.t, world.intr, (world.x, world.y, world.yaw))
        assert cmd.block is not None
        out.append((cmd.block.phase, cmd.reason, cmd.linear_m_s, cmd.angular_rad_s))
        world.move(cmd.linear_m_s, cmd.angular_rad_s)
        if cmd.block.phase in (BlockPhase.DONE, BlockPhase.STOPPED) or cmd.block.phase is until:
            break
    return out


def phases(log: list[tuple[BlockPhase, str, float, float]]) -> list[BlockPhase]:
    seen: list[BlockPhase] = []
    for phase, *_ in log:
        if not seen or seen[-1] is not phase:
            seen.append(phase)
    return seen


def test_two_rows_go_through_every_phase_in_order_and_turn_left() -> None:
    cfg = config()
    world = World(cfg)
    follower = BlockFollower(Planner(cfg))
    log = run(follower, world, 900)
    assert phases(log) == [
        BlockPhase.FOLLOW_ROW,
        BlockPhase.ROW_END,
        BlockPhase.EXIT,
        BlockPhase.TURN,
        BlockPhase.ENTER,
        BlockPhase.FOLLOW_ROW,
        BlockPhase.ROW_END,
        BlockPhase.EXIT,
        BlockPhase.DONE,
    ]
    assert log[0][1].startswith("block follow_row row 1/2; ")
    assert log[-1][1] == "block done row 2/2: block done: 2 rows"
    assert follower.turns == 1 and len(follower.turn_times_s) == 1
    # The turn went left (y > 0) by about one row spacing, and the robot left the second
    # row past its far end (x < 0), heading back.
    turn = [i for i, (p, *_) in enumerate(log) if p is BlockPhase.TURN]
    assert all(w >= 0.0 for _, _, _, w in log[turn[0] : turn[-1]])
    assert world.x < 0.0 and math.cos(world.yaw) < -0.9
    assert abs(world.y - SPACING) < 0.3


def test_first_right_turns_right() -> None:
    cfg = config(first="right", rows=2)
    follower = BlockFollower(Planner(cfg))
    world = World(cfg)
    log = run(follower, world, 400, until=BlockPhase.ENTER)
    assert log[-1][0] is BlockPhase.ENTER
    turn = [(v, w) for p, _, v, w in log if p is BlockPhase.TURN]
    assert turn and all(w <= 0.0 for _, w in turn)
    assert world.y < -2.0


def test_every_manoeuvre_command_is_within_the_limits_and_says_its_phase() -> None:
    cfg = config()
    follower = BlockFollower(Planner(cfg))
    log = run(follower, World(cfg), 400, until=BlockPhase.ENTER)
    for phase, reason, v, w in log:
        assert reason.startswith(f"block {phase.value} row ")
        assert 0.0 <= v <= cfg.control.max_linear_m_s
        assert abs(w) <= cfg.control.max_angular_rad_s
    turn = [v for p, _, v, _ in log if p is BlockPhase.TURN]
    assert max(turn) <= cfg.block.turn_speed_m_s


def test_the_obstacle_stop_holds_in_the_turn_and_the_turn_goes_on_after_it() -> None:
    cfg = config()
    follower = BlockFollower(Planner(cfg))
    world = World(cfg)
    run(follower, world, 400, until=BlockPhase.TURN)
    world.obstacle = True
    depth, rgb = world.frame()
    cmd = follower.step(depth, rgb, world.t, world.intr, (world.x, world.y, world.yaw))
    assert cmd.is_stop and cmd.source is Source.OBSTACLE
    assert cmd.block is not None and cmd.block.phase is BlockPhase.TURN
    assert cmd.reason.startswith("block turn row 1/2; obstacle")
    world.obstacle = False
    world.t += DT
    log = run(follower, world, 400, until=BlockPhase.ENTER)
    assert log[-1][0] is BlockPhase.ENTER


def test_no_odometry_stops_for_good_until_reset() -> None:
    cfg = config()
    follower = BlockFollower(Planner(cfg))
    world = World(cfg)
    depth, rgb = world.frame()
    cmd = follower.step(depth, rgb, 0.0, world.intr, None)
    assert cmd.is_stop and cmd.reason == "block stopped row 1/2: no odometry"
    again = follower.step(depth, rgb, 0.1, world.intr, (0.0, 0.0, 0.0))
    assert again.is_stop and again.reason == "block stopped row 1/2: no odometry"
    follower.reset()
    assert not follower.step(depth, rgb, 0.2, world.intr, (0.0, 0.0, 0.0)).is_stop


@pytest.mark.parametrize(
    ("odom", "message"),
    [
        ((3.0, 0.0, 0.0), "odometry implausible: moved 3.00 m in 0.10 s"),
        ((0.0, 0.0, 1.0), "odometry implausible: turned 1.00 rad in 0.10 s"),
        ((math.nan, 0.0, 0.0), "odometry not finite: (nan, 0.0, 0.0)"),
        (("a", 0.0, 0.0), "odometry unreadable: ('a', 0.0, 0.0)"),
    ],
)
def test_implausible_odometry_stops_with_the_reason(odom: object, message: str) -> None:
    cfg = config()
    follower = BlockFollower(Planner(cfg))
    world = World(cfg)
    depth, rgb = world.frame()
    assert not follower.step(depth, rgb, 0.0, world.intr, (0.0, 0.0, 0.0)).is_stop
    cmd = follower.step(depth, rgb, 0.1, world.intr, odom)  # type: ignore[arg-type]
    assert cmd.is_stop and cmd.reason == f"block stopped row 1/2: {message}"
    assert follower.state.phase is BlockPhase.STOPPED and follower.state.why == message


def test_an_entrance_never_seen_stops_after_the_budget() -> None:
    cfg = config(enter_budget_m=1.0)
    follower = BlockFollower(Planner(cfg))
    world = World(cfg)
    run(follower, world, 400, until=BlockPhase.ENTER)
    world.blind = True
    log = run(follower, world, 100)
    assert log[-1][0] is BlockPhase.STOPPED
    assert "the next row's entrance not found within 1 m after the turn" in log[-1][1]
    assert log[-1][2] == 0.0 and log[-1][3] == 0.0


def test_a_turn_that_takes_too_long_stops() -> None:
    cfg = config(turn_timeout_s=5.0)
    follower = BlockFollower(Planner(cfg))
    world = World(cfg)
    run(follower, world, 400, until=BlockPhase.TURN)
    world.obstacle = True  # the robot waits in front of it ...
    log = run(follower, world, 80)
    assert log[-1][0] is BlockPhase.STOPPED
    assert log[-1][1] == "block stopped row 1/2: the turn took more than 5 s"


def test_a_headland_too_shallow_for_the_turn_stops_at_the_exit() -> None:
    cfg = config(headland_m=4.0, exit_m=3.0)
    follower = BlockFollower(Planner(cfg))
    log = run(follower, World(cfg), 400)
    assert phases(log)[-2:] == [BlockPhase.EXIT, BlockPhase.STOPPED]
    # room 4 - 3 - 0.6 - 0.35 m: needs 3 + 0.6 + 0.6 + 0.35 = 4.55 m
    assert log[-1][1].startswith("block stopped row 1/2: headland 4.0 m too shallow")


def test_one_row_is_done_after_its_exit() -> None:
    cfg = config(rows=1)
    follower = BlockFollower(Planner(cfg))
    world = World(cfg)
    log = run(follower, world, 400)
    assert phases(log)[-1] is BlockPhase.DONE
    assert log[-1][1] == "block done row 1/1: block done: 1 rows"
    assert world.x > ROW_END_X + cfg.block.exit_m - 0.2


def test_bad_row_spacing_is_refused() -> None:
    follower = BlockFollower(Planner(config()))
    with pytest.raises(ValueError, match=r"^row spacing must be 1-6 m, got 0.5$"):
        follower.reset(row_spacing_m=0.5)
    follower.reset(row_spacing_m=3.0)
    assert follower.spacing_m == 3.0


def test_an_entrance_blocked_too_long_stops_with_the_reason() -> None:
    cfg = config(enter_blocked_s=1.0)
    follower = BlockFollower(Planner(cfg))
    world = World(cfg)
    run(follower, world, 400, until=BlockPhase.ENTER)
    world.obstacle = True
    log = run(follower, world, 30)
    assert log[-1][0] is BlockPhase.STOPPED
    assert log[-1][1] == (
        "block stopped row 1/2: the next row's entrance blocked for 1 s after the turn "
        "(an obstacle, or the turn ended in front of a canopy end)"
    )
    # the waits before it were obstacle stops in the enter phase
    assert all(p is BlockPhase.ENTER and "obstacle" in r for p, r, _, _ in log[:-1])


class FalseEnd(World):
    """The first row's walls seem to end 3 m ahead while the robot drives from x = 4 to 5 m
    (sunlight or a person hiding them, as the row-end tracker might still be fooled)."""

    def frame(self) -> tuple[np.ndarray, np.ndarray]:
        if 4.0 <= self.x < 5.0 and math.cos(self.yaw) > 0:
            self.i += 1
            return render(self.scene.with_(row_end_m=3.0), self.intr, self.i)
        return super().frame()


def test_walls_seen_continuing_withdraw_a_false_row_end() -> None:
    cfg = config(rows=1)
    # The abrupt end reads far less often than the frames before: the washout test would
    # hide it. Off, the tracker is fooled, and the follower must recover.
    cfg = replace(cfg, row_end=replace(cfg.row_end, washout_drop=1.0))
    world = FalseEnd(cfg)
    follower = BlockFollower(Planner(cfg))
    log = run(follower, world, 600)
    assert phases(log) == [
        BlockPhase.FOLLOW_ROW,
        BlockPhase.ROW_END,  # the false end, ~3 m ahead of x = 4.x
        BlockPhase.FOLLOW_ROW,  # withdrawn once the walls are seen running on
        BlockPhase.ROW_END,
        BlockPhase.EXIT,
        BlockPhase.DONE,
    ]
    back = next(r for p, r, *_ in log if r.startswith("block follow_row row 1/1; the walls"))
    assert "row end withdrawn" in back
    # It drove the whole row: past the real end (12 m) by the exit, not stopped at 7 m.
    assert world.x > ROW_END_X + 0.5


def test_the_manoeuvre_keeps_the_acceleration_limits() -> None:
    cfg = config()
    control = replace(cfg.control, max_linear_accel_m_s2=0.5, max_angular_accel_rad_s2=1.0)
    cfg = replace(cfg, control=control)
    world = World(cfg)
    follower = BlockFollower(Planner(cfg))
    log = run(follower, world, 1200)
    assert phases(log)[-1] is BlockPhase.DONE and follower.turns == 1
    # Frame to frame (0.1 s): at most 0.05 m/s and 0.1 rad/s apart, stops excepted (a stop
    # is never shaped; the command after it ramps up from zero).
    steps = 0
    for (_, _, v0, w0), (phase, reason, v1, w1) in zip(log, log[1:], strict=False):
        if v1 == 0.0 and w1 == 0.0:
            continue
        assert abs(v1 - v0) <= 0.05 + 1e-9, (phase, reason)
        assert abs(w1 - w0) <= 0.1 + 1e-9, (phase, reason)
        steps += phase is not BlockPhase.FOLLOW_ROW
    assert steps > 100  # the manoeuvre's own commands were checked


def _drive_second_row(follower: BlockFollower, world: World, drift_m: float) -> list:
    """Drive until done or stopped; in the second row's first metres the odometry slides
    ``drift_m`` to the robot's right (heading back: -y in the world), 0.1 m per frame."""
    out = []
    slid = 0.0
    for _ in range(1200):
        depth, rgb = world.frame()
        cmd = follower.step(depth, rgb, world.t, world.intr, (world.x, world.y + slid, world.yaw))
        assert cmd.block is not None
        out.append((cmd.block.phase, cmd.reason, cmd.linear_m_s, cmd.angular_rad_s))
        world.move(cmd.linear_m_s, cmd.angular_rad_s)
        if follower.row == 2 and cmd.block.phase is BlockPhase.FOLLOW_ROW:
            slid = max(slid - 0.1, -drift_m) if drift_m > 0 else slid
        if cmd.block.phase in (BlockPhase.DONE, BlockPhase.STOPPED):
            break
    return out


def test_a_lane_centre_far_from_the_planned_one_stops_as_the_wrong_row() -> None:
    cfg = config()
    # The lane estimates placed by odometry put the second lane 2 m right of where the turn
    # meant to go (more than half the 2.5 m spacing): the wrong row.
    follower = BlockFollower(Planner(cfg))
    log = _drive_second_row(follower, World(cfg), drift_m=2.0)
    assert log[-1][0] is BlockPhase.STOPPED
    why = follower.why
    # Part of the slide came while the lane estimates were being taken: -1.25 to -2 m.
    assert why.startswith("wrong row: the lane entered lies -")
    assert -2.05 <= float(why.split()[6]) < -1.25
    assert why.endswith(
        "m across from the planned one (1 x 2.50 m over), more than half a row "
        "spacing (or the odometry drifted in the turn)"
    )
    assert log[-1][1] == f"block stopped row 2/2: {why}"
    assert (log[-1][2], log[-1][3]) == (0.0, 0.0)
    # 1 m is within half a spacing: the same row, driven to the end; 0 = off.
    follower = BlockFollower(Planner(cfg))
    assert _drive_second_row(follower, World(cfg), drift_m=1.0)[-1][0] is BlockPhase.DONE
    off = config(wrong_row_check_m=0.0)
    follower = BlockFollower(Planner(off))
    assert _drive_second_row(follower, World(off), drift_m=2.0)[-1][0] is BlockPhase.DONE


class EarlyEnd(World):
    """From x = 8 to 8.5 m the first row's walls seem to end 2.5 m ahead of the camera (a
    long hole in a sparse canopy); from there on the real end, 12 m, is seen."""

    def frame(self) -> tuple[np.ndarray, np.ndarray]:
        if 8.0 <= self.x < 8.5 and math.cos(self.yaw) > 0:
            self.i += 1
            return render(self.scene.with_(row_end_m=2.5), self.intr, self.i)
        return super().frame()


def test_a_row_end_seen_farther_out_moves_the_end_point_out() -> None:
    cfg = config(rows=1)
    cfg = replace(cfg, row_end=replace(cfg.row_end, washout_drop=1.0))  # fooled, as above
    world = EarlyEnd(cfg)
    follower = BlockFollower(Planner(cfg))
    log = run(follower, world, 400, until=BlockPhase.EXIT)
    assert phases(log) == [BlockPhase.FOLLOW_ROW, BlockPhase.ROW_END, BlockPhase.EXIT]
    # The event put the end ~2.7 m ahead of x = 8.x (about 11 m); the walls then seen ending
    # at 12 m moved it out: the exit starts at the real end, not a metre inside the row.
    assert world.x == pytest.approx(ROW_END_X, abs=0.3)


def _enter_from(cfg: VinenavConfig, yaw_error_rad: float, world: World | None = None) -> tuple:
    """Drive to the entrance, turn the robot ``yaw_error_rad`` (left positive) off the next
    lane's direction, then on until the second row is handed over or the follower stops;
    (follower, world, [(phase, source, reason)])."""
    world = world or World(cfg)
    follower = BlockFollower(Planner(cfg))
    run(follower, world, 400, until=BlockPhase.ENTER)
    world.yaw = math.atan2(math.sin(world.yaw + yaw_error_rad), math.cos(world.yaw + yaw_error_rad))
    out = []
    for _ in range(200):
        depth, rgb = world.frame()
        cmd = follower.step(depth, rgb, world.t, world.intr, (world.x, world.y, world.yaw))
        assert cmd.block is not None
        out.append((cmd.block.phase, cmd.source, cmd.reason))
        if cmd.block.phase is not BlockPhase.ENTER:
            break
        world.move(cmd.linear_m_s, cmd.angular_rad_s)
    return follower, world, out


def test_the_next_row_is_handed_over_only_once_lined_up_with_it() -> None:
    cfg = config()
    # 0.3 rad (17 deg) off the lane at the entrance: the window and the walls are in view
    # at once (the old follower handed over after enter_frames = 3 frames, at an angle).
    follower, world, log = _enter_from(cfg, 0.3)
    assert log[-1][0] is BlockPhase.FOLLOW_ROW and follower.row == 2
    entering = log[:-1]
    assert len(entering) > cfg.block.enter_frames
    # The follower steered the entrance itself, on odometry ...
    assert all(src is Source.ODOMETRY for _, src, _ in entering)
    assert any("lining up: heading +" in r for *_, r in entering)
    # ... and handed over within 0.12 rad of the lane (heading back, -x) and 0.15 m of its
    # centre (y = 2.5 m; the depth's centre agrees with the planned one here).
    assert abs(math.atan2(math.sin(world.yaw - math.pi), math.cos(world.yaw - math.pi))) <= 0.12
    assert abs(world.y - SPACING) <= 0.15 + 0.05


def test_an_entrance_not_lined_up_within_the_budget_stops_with_the_offset() -> None:
    cfg = config(enter_budget_m=0.3)
    world = World(cfg)
    follower = BlockFollower(Planner(cfg))
    run(follower, world, 400, until=BlockPhase.ENTER)
    world.y += 0.6  # 0.6 m to the robot's right (heading back, -x): +y, across the old lane
    log = run(follower, world, 100)
    assert log[-1][0] is BlockPhase.STOPPED
    why = follower.why
    assert why.startswith("the next row's entrance not found within 0.3 m after the turn (")
    assert why.endswith(" m across its centre line)")
    # 0.3 m of pure pursuit (look-ahead 0.6 m) takes back only part of the 0.6 m.
    across = float(why.split("deg, ")[1].split(" m")[0])
    assert 0.3 <= across <= 0.6
    assert log[-1][1] == f"block stopped row 1/2: {why}"
    assert log[-1][2:] == (0.0, 0.0)


class ShortSight(World):
    """A depth camera that reads nothing beyond 5 m: in the row's last ~3.5 m the planner's
    window is 'too large' (the open headland) and it stops, before the walls' end is within
    the tracker's trigger (set to 1.5 m here)."""

    def __init__(self, cfg: VinenavConfig) -> None:
        super().__init__(cfg)
        self.scene = self.scene.with_(range_m=5.0)


def _short_sight(stop_end_m: float) -> VinenavConfig:
    cfg = config(rows=1, stop_end_m=stop_end_m)
    return replace(cfg, row_end=replace(cfg.row_end, trigger_m=1.5))


def test_a_planner_stop_with_the_walls_ending_near_is_the_row_end() -> None:
    cfg = _short_sight(6.0)
    world = ShortSight(cfg)
    follower = BlockFollower(Planner(cfg))
    log = run(follower, world, 400, until=BlockPhase.EXIT)
    assert phases(log) == [BlockPhase.FOLLOW_ROW, BlockPhase.ROW_END, BlockPhase.EXIT]
    # The planner stopped for want of a window (3 frames, the tracker's min_frames; the
    # third one already the row end's) ...
    end = next(i for i, (p, *_) in enumerate(log) if p is BlockPhase.ROW_END)
    assert all(r.endswith("; window too large") for _, r, *_ in log[end - 2 : end + 1])
    # ... with the walls ending ~3.5 m ahead of the camera, ~4.2 m ahead of the footprint
    # centre (the camera 0.2 m ahead of it, some 0.5 m past the first stop): on odometry.
    first = log[end + 1][1]
    assert first.startswith("block row_end row 1/1; to the row end, ")
    assert 3.5 <= float(first.split(", ")[1].split(" m")[0]) <= 4.5
    assert world.x == pytest.approx(ROW_END_X, abs=0.3)


def test_without_stop_end_the_planner_stop_holds_in_the_row() -> None:
    cfg = _short_sight(0.0)
    world = ShortSight(cfg)
    follower = BlockFollower(Planner(cfg))
    log = run(follower, world, 300)
    assert phases(log) == [BlockPhase.FOLLOW_ROW]
    assert log[-1][2:] == (0.0, 0.0) and world.x < ROW_END_X - 2.5


def test_a_window_without_lane_walls_is_not_followed_off_the_lanes_heading() -> None:
    follower = BlockFollower(Planner(config()))
    follower.planner.last_lane = None  # the window came without both lane walls
    follower._ref_yaw = 0.0  # the lane's heading while the walls were last seen
    turning_on = Command(1.0, -0.5, Source.DEPTH, "window found; lane walls not seen")
    # 0.3 rad right of the lane's heading and turning on to the right: back at -dev, at the
    # headland speed (0.5 m/s), shaped like the manoeuvre's own commands (odometry).
    held = follower._held(turning_on, (3.0, -0.2, -0.3))
    assert held.source is Source.ODOMETRY
    assert (held.linear_m_s, held.angular_rad_s) == (0.5, pytest.approx(0.3))
    assert held.reason == (
        "window found; lane walls not seen; turned -17 deg off the lane without its walls: "
        "back towards its heading"
    )
    # Within 0.15 rad, or turning back already: the planner's command as it is.
    assert follower._held(turning_on, (3.0, -0.2, -0.1)) is turning_on
    back = replace(turning_on, angular_rad_s=0.4)
    assert follower._held(back, (3.0, -0.2, -0.3)) is back
    # The CNN backup's commands are not the window's: as they are.
    cnn = replace(turning_on, source=Source.CNN)
    assert follower._held(cnn, (3.0, -0.2, -0.3)) is cnn
