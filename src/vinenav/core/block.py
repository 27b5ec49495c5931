"""Whole-block driving: the row follower, the row end, the headland turn and the next row.

:class:`BlockFollower` wraps a :class:`~vinenav.core.planner.Planner` and drives a
serpentine of ``block.rows`` rows (:class:`~vinenav.core.settings.BlockConfig`)::

    follower = BlockFollower(planner)            # planner.config.block configures it
    cmd = follower.step(depth, rgb, stamp_s, intrinsics, odom=(x_m, y_m, yaw_rad))
    cmd.block                                    # BlockState: phase, row, rows, turns, why

One call per frame pair, like :meth:`Planner.step` (it never raises); ``odom`` is the wheel
odometry's pose in its own frame (drift allowed: only its change over a few metres is
used). ``reset(row_spacing_m=None)`` starts a new block (optionally with this block's row
spacing). The phases (:class:`~vinenav.core.types.BlockPhase`):

- ``follow_row``: the planner drives; its row-end estimate (``Command.row_end``, believed
  after ``min_row_m`` of the row) fixes the row end's point in the odometry frame;
- ``row_end``: the planner drives on to that point where it sees its window (straight on
  the lane's odometry heading where it does not: the open headland; the CNN backup's
  bearing, which weaves in a see-through row's last metres, gives way to it too); an
  estimate that puts the walls' end farther out moves the point out (never in);
- ``exit``: straight on for ``exit_m``, so the footprint clears the canopy (after the last
  row: ``done``, a stop);
- ``turn``: the headland turn of :mod:`vinenav.core.headland` into the lane ``skip`` rows
  over (``first`` side first, then alternating), by pure pursuit on the odometry;
- ``enter``: the follower lines up with the next row itself, by pure pursuit along its
  centre line: the planned one, drawn towards the one the depth's lane estimates place
  (:meth:`BlockFollower._line_up`; farther than ``ENTER_TRUST_SPACING`` of a spacing off the
  plan it is a neighbouring lane seen through a sparse canopy). The planner steers again only
  once it sees its window and walls beside the robot (the lane estimate's, or the row-end
  measure's running on) in ``enter_frames`` frames in a row with the robot lined up
  (heading within ``ENTER_MAX_HEADING_RAD`` of the lane, centre within
  ``ENTER_MAX_OFFSET_M``): handed over at an angle, its window can lie in the canopy of a
  see-through row end. Then ``follow_row`` again, and ``wrong_row_check_m`` into it the
  lane's centre (its lane estimates placed by odometry) must lie within half a row spacing
  of the one planned at the turn, else it stops: the wrong row.

In ``follow_row``, a planner stop for want of a window (no obstacle, the camera fine) while
the walls are seen ending within ``stop_end_m``, on the tracker's ``min_frames`` frames in a
row, also fixes the row end there (withdrawn when the walls are seen running on, or ending
beyond ``release_m``, on as many): a see-through canopy's last metres can leave the
planner without a window before its tracker's ``trigger_m``, and standing there helps no
one.

In the row (and in ``row_end``), a window without lane walls that turns the robot more than
``FOLLOW_MAX_DEV_RAD`` off the lane's heading (its odometry travel while the walls were last
seen) is not followed further off: the follower turns back towards the heading.

A row end the planner withdraws (its tracker sees the walls continuing again, in ``row_end``
or ``exit``: a false event) sends the follower back to ``follow_row``. Outside the row, the
follower's commands keep the control section's acceleration limits (its own
:class:`~vinenav.core.shaping.CommandShaper`; the planner's starts from what went out too).

The planner runs on every frame, so the obstacle stop holds in every phase (a stop, the
phase kept), and a frame the planner cannot use stops the manoeuvre too. When unsure it
stops for good (``stopped``, until :meth:`reset`) and says why: no plausible odometry,
no turn that fits the headland, a turn past ``turn_timeout_s``, no entrance within
``enter_budget_m``, the entrance held by the obstacle stop for ``enter_blocked_s``. Every
command passes :func:`~vinenav.core.planner.bounded`; its reason starts with the block state
(``block turn row 1/6; ...``).
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from dataclasses import replace

import numpy as np

from vinenav.core.frames import stamp_seconds
from vinenav.core.headland import PathFollower, Pose, plan_turn, straight
from vinenav.core.planner import Planner, bounded
from vinenav.core.shaping import CommandShaper
from vinenav.core.types import BlockPhase, BlockState, Command, Source
from vinenav.errors import FrameError

log = logging.getLogger(__name__)

#: Planner stops that mean the camera cannot be trusted (the obstacle check with it).
CAMERA_PROBLEMS = ("bad frame", "planner error", "frozen camera")
#: The lane's direction is the mean odometry heading over this last stretch of a row.
HEADING_WINDOW_M = 3.0
#: Odometry may turn this much (rad) beyond what the angular limit allows between frames.
MAX_YAW_JUMP_RAD = 0.5
#: A row-end estimate this much beyond the row end's point moves the point out.
END_MOVE_M = 0.5
#: Lane estimates needed in a new row before its centre is checked against the plan.
WRONG_ROW_SAMPLES = 5
#: Entering a row, the last this many depth lane estimates place the lane centre (median).
ENTER_SAMPLES = 5
#: The depth's lane centre replaces the planned one only within this share of a row
#: spacing of it (farther: a neighbouring lane seen through a sparse canopy).
ENTER_TRUST_SPACING = 0.35
#: The line followed moves towards the depth's by at most this a frame.
ENTER_LINE_STEP_M = 0.01
#: In the row, a window without lane walls (a see-through canopy) that turns the robot more
#: than this off the lane's heading (its travel while the walls were seen) is not followed
#: further off: the follower steers back towards the heading instead.
FOLLOW_MAX_DEV_RAD = 0.15
#: Turning back towards the lane's heading: rad/s per rad off it (the command is bounded after).
FOLLOW_TURN_BACK_GAIN = 1.0
#: The path's direction turns towards the walls' lines' by at most this a frame ...
ENTER_YAW_STEP_RAD = 0.01
#: ... and at most this far from the planned one (farther: the walls' lines are wrong).
ENTER_MAX_YAW_FIX_RAD = 0.3
#: Walls running on in the row-end measure (without a lane estimate) count as the row's
#: walls only this far on from the turn's end: inside the row, past its see-through end.
ENTER_BLIND_M = 1.0
#: The row is handed to the planner only with the robot lined up with it: heading within
#: this of the lane's direction (odometry) ...
ENTER_MAX_HEADING_RAD = 0.12
#: ... and the lane centre (depth, else the planned one) within this across.
ENTER_MAX_OFFSET_M = 0.15


def _walls_continue(cmd: Command) -> bool:
    """The planner's row-end tracker has re-armed: the walls are seen running on."""
    return cmd.row_end is not None and not cmd.row_end.ending


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


class BlockFollower:
    """See the module docstring."""

    def __init__(self, planner: Planner) -> None:
        self.planner = planner
        # The follower drives the rest of the row and the headland on odometry itself: the
        # single-row run-out (a stop at the row end) would hold it there.
        planner.run_out.enabled = False
        self.config = planner.config.block
        self.control = planner.config.control
        self.spacing_m = self.config.row_spacing_m
        #: The control section's acceleration limits (and smoothing) on what the follower
        #: sends while it manoeuvres; the planner shapes its own commands in the row.
        self.shaper = CommandShaper(self.control)
        self.reset()

    # --- state ----------------------------------------------------------------------------
    def reset(self, row_spacing_m: float | None = None) -> None:
        """A new block from its first row; ``row_spacing_m`` this block's spacing (None:
        ``block.row_spacing_m``). The planner is reset too."""
        if row_spacing_m is not None:
            if not (math.isfinite(row_spacing_m) and 1.0 <= row_spacing_m <= 6.0):
                raise ValueError(f"row spacing must be 1-6 m, got {row_spacing_m}")
            self.spacing_m = float(row_spacing_m)
        self.planner.reset()
        self.shaper.reset()
        self.phase = BlockPhase.FOLLOW_ROW
        self.row = 1
        self.turns = 0
        self.why = ""
        self._last: tuple[Pose, float] | None = None
        self._stamp = 0.0
        self._history: deque[tuple[float, float, float, float]] = deque()  # x, y, yaw, along
        self._along = 0.0
        self._row_start_along = 0.0
        self._offsets: deque[tuple[float, float, float]] = deque(maxlen=15)
        self._end_point: tuple[float, float] | None = None
        #: After a turn: the planned lane centre across the last lane (normal x, y, offset).
        self._expect: tuple[float, float, float] | None = None
        self._lane_yaw = 0.0
        self._path: PathFollower | None = None
        #: Entering: the centre line the path follows (across the last lane, as _expect).
        self._entry_line = 0.0
        self._line_now = 0.0
        self._entry_seen: deque[float] = deque(maxlen=ENTER_SAMPLES)
        #: The lane's heading (odometry) while the planner last saw both walls in this row.
        self._ref_yaw: float | None = None
        #: Entering: the lane's direction as the walls' lines give it, less the planned one.
        self._entry_yaws: deque[float] = deque(maxlen=ENTER_SAMPLES)
        self._entry_yaw = 0.0
        self._path_yaw = 0.0
        #: The row end was fixed by a planner stop near the walls' end, not by the tracker.
        self._early = False
        self._stop_end = 0
        self._continuing = 0
        self._phase_start: tuple[Pose, float] | None = None
        self._hits = 0
        self._armed = False
        self._blocked_since: float | None = None
        #: Seconds (stamp time) of each finished turn: from the row end to the next row.
        self.turn_times_s: list[float] = []
        self._turn_began_s: float | None = None

    @property
    def state(self) -> BlockState:
        return BlockState(self.phase, self.row, self.config.rows, self.turns, self.why)

    def side(self) -> int:
        """+1 when the next turn goes left, -1 right (the first side, then alternating)."""
        first = 1 if self.config.first == "left" else -1
        return first if self.turns % 2 == 0 else -first

    # --- the step ---------------------------------------------------------------------------
    def step(
        self,
        depth: np.ndarray,
        rgb: np.ndarray | None = None,
        stamp_s: object = None,
        intrinsics: object = None,
        odom: Pose | None = None,
    ) -> Command:
        """The command for one frame pair and odometry pose; never raises."""
        cmd = self.planner.step(depth, rgb, stamp_s, intrinsics)  # type: ignore[arg-type]
        try:
            stamp = time.monotonic() if stamp_s is None else stamp_seconds(stamp_s)
        except FrameError:
            stamp = self._last[1] if self._last is not None else 0.0
        self._stamp = stamp
        if self.phase in (BlockPhase.DONE, BlockPhase.STOPPED):
            return self._out(Command.stop(self.why))
        problem, pose = self._odometry(odom, stamp)
        if problem:
            return self._halt(problem)
        assert pose is not None
        if self.phase is BlockPhase.FOLLOW_ROW:
            return self._follow(cmd, pose)
        started = self._phase_start
        late = started is not None and stamp - started[1] > self.config.turn_timeout_s
        if self.phase is BlockPhase.TURN and late:  # waits for an obstacle included
            return self._halt(f"the turn took more than {self.config.turn_timeout_s:g} s")
        # The manoeuvre: the obstacle stop and an unusable camera stop it (phase kept).
        if cmd.source is Source.OBSTACLE or cmd.reason.startswith(CAMERA_PROBLEMS):
            if self.phase is BlockPhase.ENTER and cmd.source is Source.OBSTACLE:
                self._blocked_since = stamp if self._blocked_since is None else self._blocked_since
                if stamp - self._blocked_since > self.config.enter_blocked_s:
                    return self._halt(
                        f"the next row's entrance blocked for {self.config.enter_blocked_s:g} s "
                        "after the turn (an obstacle, or the turn ended in front of a canopy end)"
                    )
            return self._out(cmd)
        self._blocked_since = None
        if self.phase in (BlockPhase.ROW_END, BlockPhase.EXIT) and self._continues(cmd):
            return self._withdraw(cmd, pose)
        if self.phase is BlockPhase.ROW_END:
            return self._row_end(cmd, pose)
        if self.phase is BlockPhase.EXIT:
            return self._exit(pose, stamp)
        if self.phase is BlockPhase.TURN:
            return self._turn(pose, stamp)
        return self._enter(cmd, pose, stamp)

    # --- phases -----------------------------------------------------------------------------
    def _follow(self, cmd: Command, pose: Pose) -> Command:
        self._remember(pose)
        cmd = self._held(cmd, pose)
        if cmd.source is Source.DEPTH and cmd.lateral_m is not None:
            # Where the lane centre lies in the odometry frame: the robot, less its offset
            # left of the centre (kept as a point; the lane's direction is known later).
            self._offsets.append((pose[0], pose[1], cmd.lateral_m))
        wrong = self._wrong_row()
        if wrong:
            return self._halt(wrong)
        end = cmd.row_end
        if end is not None and not end.ending:
            self._armed = True  # the walls seen running on: this row's end is still to come
        ending = end is not None and (end.event or (end.ending and self._armed))
        # A planner stop for want of a window with the walls ending near, on as many frames
        # as the tracker's own event needs: the row end, before its trigger_m.
        self._stop_end = self._stop_end + 1 if self._stopped_at_end(cmd) else 0
        early = not ending and self._stop_end >= self.planner.config.row_end.min_frames
        if (ending or early) and self._along - self._row_start_along >= self.config.min_row_m:
            assert end is not None
            distance = end.distance_m
            self._lane_yaw = self._heading(pose)
            d = max(0.0, distance if distance is not None else 0.0)
            self._end_point = (
                pose[0] + d * math.cos(self._lane_yaw),
                pose[1] + d * math.sin(self._lane_yaw),
            )
            self._turn_began_s = self._last[1] if self._last is not None else None
            self._early, self._stop_end, self._continuing = early, 0, 0
            self._set(BlockPhase.ROW_END)
            log.info("row %d ends %.1f m ahead%s", self.row, d, " (planner stopped)" * early)
        return self._out(cmd)

    def _held(self, cmd: Command, pose: Pose) -> Command:
        """The planner's command, or, where its window comes without lane walls and turns
        the robot on away from the lane's heading (more than ``FOLLOW_MAX_DEV_RAD``), a turn
        back towards it: through a see-through canopy the window can lie in the wall."""
        if cmd.source is not Source.DEPTH:
            return cmd
        if self.planner.last_lane is not None:
            self._ref_yaw = self._heading(pose)
            return cmd
        if self._ref_yaw is None:
            return cmd
        dev = _wrap(pose[2] - self._ref_yaw)
        if abs(dev) <= FOLLOW_MAX_DEV_RAD or cmd.angular_rad_s * dev <= 0.0:
            return cmd
        return Command(
            min(cmd.linear_m_s, self.config.turn_speed_m_s),
            -FOLLOW_TURN_BACK_GAIN * dev,
            Source.ODOMETRY,
            f"{cmd.reason}; turned {math.degrees(dev):+.0f} deg off the lane without its "
            "walls: back towards its heading",
        )

    def _stopped_at_end(self, cmd: Command) -> bool:
        """The planner stopped for want of a window (not an obstacle, not the camera) with
        the walls seen ending within ``stop_end_m`` ahead."""
        end = cmd.row_end
        limit = self.config.stop_end_m
        if limit <= 0.0 or end is None or end.distance_m is None or end.distance_m > limit:
            return False
        return (
            cmd.is_stop and cmd.source is Source.STOP and not cmd.reason.startswith(CAMERA_PROBLEMS)
        )

    def _wrong_row(self) -> str:
        """Why the lane entered is not the planned one ("" when it is, or not yet known):
        ``wrong_row_check_m`` into it, its centre from the lane estimates and odometry, across
        the last lane's direction, against the centre planned at the turn."""
        check_m = self.config.wrong_row_check_m
        if self._expect is None or check_m <= 0.0 or len(self._offsets) < WRONG_ROW_SAMPLES:
            return ""
        if self._along - self._row_start_along < check_m:
            return ""
        nx, ny, planned = self._expect
        self._expect = None  # once per row: over a long row odometry drifts by itself
        # Heading back, the robot's left is the last lane's right: the centre lies at the
        # robot's position plus its offset left of it.
        centre = float(np.median([x * nx + y * ny + off for x, y, off in self._offsets]))
        error = centre - planned
        if abs(error) <= 0.5 * self.spacing_m:
            log.info("row %d: the lane centre lies %+.2f m from the planned one", self.row, error)
            return ""
        return (
            f"wrong row: the lane entered lies {error:+.2f} m across from the planned one "
            f"({self.config.skip} x {self.spacing_m:.2f} m over), more than half a row "
            "spacing (or the odometry drifted in the turn)"
        )

    def _continues(self, cmd: Command) -> bool:
        """The walls are seen running on: the row end is false. A row end of the tracker's
        is false when its tracker re-arms; one fixed by a planner stop (the tracker never
        fired) when the walls are seen continuing, or ending beyond ``release_m``, on
        ``min_frames`` frames in a row (until the tracker fires after all)."""
        if not self._early:
            return _walls_continue(cmd)
        end = cmd.row_end
        if end is not None and end.ending:
            self._early = False  # the tracker has fired: its re-arming decides from here
            return False
        cfg = self.planner.config.row_end
        beyond = end is not None and end.distance_m is not None and end.distance_m > cfg.release_m
        self._continuing = (
            self._continuing + 1 if beyond or self.planner.row_end.last_sight.continues else 0
        )
        return self._continuing >= cfg.min_frames

    def _withdraw(self, cmd: Command, pose: Pose) -> Command:
        """The walls are seen continuing after all (the row-end event was false: sunlight,
        something that hid them): back to following this row."""
        log.warning("row %d: the walls continue, the row end is withdrawn", self.row)
        self._end_point, self._path, self._turn_began_s = None, None, None
        self._armed, self._early = True, False
        self._set(BlockPhase.FOLLOW_ROW)
        self._remember(pose)
        return self._out(
            replace(cmd, reason=f"the walls continue: row end withdrawn; {cmd.reason}")
        )

    def _row_end(self, cmd: Command, pose: Pose) -> Command:
        assert self._end_point is not None
        yaw = self._lane_yaw
        seen = cmd.row_end.distance_m if cmd.row_end is not None else None
        if seen is not None:
            # The walls seen ending farther on than first thought (a sparse canopy's long
            # hole fired the event early): the end moves out, never in (turning inside the
            # row is the danger).
            c, s = math.cos(yaw), math.sin(yaw)
            x, y = pose[0] + seen * c, pose[1] + seen * s
            beyond = (x - self._end_point[0]) * c + (y - self._end_point[1]) * s
            if beyond > END_MOVE_M:
                log.info("row %d: the row end moves %.1f m farther out", self.row, beyond)
                self._end_point, self._path = (x, y), None
        along = (pose[0] - self._end_point[0]) * math.cos(yaw) + (
            pose[1] - self._end_point[1]
        ) * math.sin(yaw)
        if along >= 0.0:
            self._path = self._follower(straight(pose, yaw, max(0.1, self.config.exit_m - along)))
            self._set(BlockPhase.EXIT)
            return self._drive(pose, "past the row end")
        if not cmd.is_stop and cmd.source is Source.DEPTH:
            self._path = None  # the straight below starts again from where the window led
            return self._out(self._held(cmd, pose))
        # No window (the open headland ahead; the CNN backup's bearing, which weaves in the
        # last metres of a see-through row): straight on along the lane.
        if self._path is None:
            self._path = self._follower(straight(pose, yaw, -along + self.config.exit_m))
        return self._drive(pose, f"to the row end, {-along:.1f} m")

    def _exit(self, pose: Pose, stamp: float) -> Command:
        assert self._path is not None
        if not self._path.done(pose):
            return self._drive(pose, f"exit {self._path.remaining_m:.1f} m")
        if self.row >= self.config.rows:
            self.phase, self.why = BlockPhase.DONE, f"block done: {self.row} rows"
            log.info("%s", self.why)
            return self._out(Command.stop(self.why))
        over = self.side() * self.config.skip * self.spacing_m
        lateral = over - self._offset(pose)
        plan = plan_turn((pose[0], pose[1], self._lane_yaw), lateral, self.config)
        if isinstance(plan, str):
            return self._halt(plan)
        # Where the next lane's centre line should lie, across the lane (checked in it).
        nx, ny = -math.sin(self._lane_yaw), math.cos(self._lane_yaw)
        self._expect = (nx, ny, pose[0] * nx + pose[1] * ny + lateral)
        log.info(
            "headland turn: %s, radius %.2f m, %.1f m into the headland, %+.2f m over",
            plan.kind,
            plan.radius_m,
            plan.depth_m,
            plan.lateral_m,
        )
        self._path = self._follower(plan.points)
        self._set(BlockPhase.TURN, pose, stamp)
        self.why = ""
        return self._drive(pose, f"{plan.kind} r {plan.radius_m:.2f} m")

    def _turn(self, pose: Pose, stamp: float) -> Command:
        assert self._path is not None
        if not self._path.done(pose):
            return self._drive(pose, f"{self._path.remaining_m:.1f} m to go")
        yaw = _wrap(self._lane_yaw + math.pi)
        self._lane_yaw = yaw
        self._hits = 0
        self._entry_seen.clear()
        self._entry_yaws.clear()
        self._entry_yaw = self._path_yaw = yaw
        self._entry_line = self._expect[2] if self._expect is not None else -self._across(pose)
        self._line_now = self._entry_line
        self._path = self._entry_path(pose)
        self._set(BlockPhase.ENTER, pose, stamp)
        return self._drive(pose, "looking for the next row")

    def _enter(self, cmd: Command, pose: Pose, stamp: float) -> Command:
        assert self._path is not None and self._phase_start is not None
        start = self._phase_start[0]
        gone = math.hypot(pose[0] - start[0], pose[1] - start[1])
        lane = self.planner.last_lane if cmd.source is Source.DEPTH else None
        # The window, and walls beside the robot: the lane estimate's, or (a see-through
        # canopy leaves the lane estimate without both inner edges) the row-end measure's
        # walls running on beyond its range, ENTER_BLIND_M on (inside the row, not at its
        # see-through end).
        found = cmd.source is Source.DEPTH and (
            lane is not None
            or self.planner.config.lane.gain_rad_s_per_m == 0
            or (self.planner.row_end.last_sight.continues and gone >= ENTER_BLIND_M)
        )
        heading = _wrap(pose[2] - self._entry_yaw)
        # The walls' lines give the heading too: odometry drifts in the turn.
        walls = None if lane is None or lane.slope is None else math.atan(lane.slope)
        offset = self._line_up(cmd, pose, heading, walls)
        heading = _wrap(pose[2] - self._entry_yaw)
        lined_up = (
            abs(heading) <= ENTER_MAX_HEADING_RAD
            and (walls is None or abs(walls) <= ENTER_MAX_HEADING_RAD)
            and abs(offset) <= ENTER_MAX_OFFSET_M
        )
        self._hits = self._hits + 1 if found and lined_up else 0
        if self._hits >= self.config.enter_frames:
            self.row += 1
            self.turns += 1
            if self._turn_began_s is not None:
                self.turn_times_s.append(stamp - self._turn_began_s)
            self._history.clear()
            self._offsets.clear()
            self._row_start_along = self._along
            self._armed = False
            self._ref_yaw = self._entry_yaw
            self._path = None
            self._set(BlockPhase.FOLLOW_ROW)
            log.info("row %d entered after %.1f m", self.row, gone)
            return self._out(cmd)
        if gone > self.config.enter_budget_m:
            seen = "window and walls seen" if found else cmd.reason
            return self._halt(
                f"the next row's entrance not found within {self.config.enter_budget_m:g} m "
                f"after the turn ({seen}; heading {math.degrees(heading):+.0f} deg, "
                f"{offset:+.2f} m across its centre line)"
            )
        what = "lining up" if found else f"entrance not seen yet ({cmd.reason})"
        return self._drive(
            pose, f"{what}: heading {math.degrees(heading):+.0f} deg, {offset:+.2f} m across"
        )

    def _across(self, pose: Pose) -> float:
        """The robot's position across the last lane (along its left normal)."""
        yaw = self._lane_yaw
        return -pose[0] * math.sin(yaw) + pose[1] * math.cos(yaw)

    def _line_up(self, cmd: Command, pose: Pose, heading: float, walls: float | None) -> float:
        """Entering: the centre line to follow and the robot's offset across it. The line is
        the planned one, drawn towards the depth's (the median of its last lane estimates,
        taken while the robot heads along the lane, when within ``ENTER_TRUST_SPACING`` of a
        spacing of the plan) by at most ``ENTER_LINE_STEP_M`` a frame: at a sparse canopy's
        row end the estimates jump, and a line that jumps with them sets the robot weaving.
        Its direction likewise: the planned one (the last lane's, reversed), turned towards
        the one the walls' lines give (``walls``: the robot's heading from them) by at most
        ``ENTER_YAW_STEP_RAD`` a frame, within ``ENTER_MAX_YAW_FIX_RAD`` of the plan."""
        # Heading back, the robot's left is the last lane's right: across the last lane the
        # centre lies at the robot's position plus its offset left of it (as _wrong_row).
        # ``_lane_yaw`` is the new lane's direction here: its left normal is -n.
        across = -self._across(pose)
        aligned = abs(heading) <= ENTER_MAX_HEADING_RAD
        if aligned and cmd.source is Source.DEPTH and cmd.lateral_m is not None:
            self._entry_seen.append(across + cmd.lateral_m)
        if walls is not None:
            self._entry_yaws.append(_wrap(pose[2] - walls - self._lane_yaw))
        planned = self._expect[2] if self._expect is not None else self._entry_line
        target = planned
        if len(self._entry_seen) >= ENTER_SAMPLES:
            seen = float(np.median(self._entry_seen))
            if abs(seen - planned) <= ENTER_TRUST_SPACING * self.spacing_m:
                target = seen
        step = min(max(target - self._line_now, -ENTER_LINE_STEP_M), ENTER_LINE_STEP_M)
        self._line_now += step
        fix = 0.0
        if len(self._entry_yaws) >= ENTER_SAMPLES:
            fix = float(np.median(self._entry_yaws))
            fix = fix if abs(fix) <= ENTER_MAX_YAW_FIX_RAD else 0.0
        now = _wrap(self._entry_yaw - self._lane_yaw)
        now += min(max(fix - now, -ENTER_YAW_STEP_RAD), ENTER_YAW_STEP_RAD)
        self._entry_yaw = _wrap(self._lane_yaw + now)
        moved = abs(self._line_now - self._entry_line) > 0.05
        if moved or abs(_wrap(self._entry_yaw - self._path_yaw)) > 0.02:
            self._entry_line = self._line_now
            self._path = self._entry_path(pose)
        return across - self._line_now

    def _entry_path(self, pose: Pose) -> PathFollower:
        """A straight along the next lane's centre line (``_entry_line`` across the last
        lane, in the direction ``_entry_yaw``), from abreast of the robot on into the row."""
        yaw = self._lane_yaw
        nx, ny = math.sin(yaw), -math.cos(yaw)  # the last lane's left normal
        off = pose[0] * nx + pose[1] * ny - self._entry_line
        foot = (pose[0] - off * nx, pose[1] - off * ny, yaw)
        self._path_yaw = self._entry_yaw
        return self._follower(straight(foot, self._entry_yaw, self.config.enter_budget_m + 1.0))

    # --- helpers ----------------------------------------------------------------------------
    def _follower(self, points: np.ndarray) -> PathFollower:
        cfg = self.config
        return PathFollower(
            points,
            cfg.turn_speed_m_s,
            self.control.max_linear_m_s,
            self.control.max_angular_rad_s,
            min(cfg.lookahead_m, max(0.2, 0.8 * cfg.min_turn_radius_m)),
        )

    def _drive(self, pose: Pose, what: str) -> Command:
        assert self._path is not None
        v, w = self._path.step(pose)
        return self._out(Command(v, w, Source.ODOMETRY, what))

    def _set(self, phase: BlockPhase, pose: Pose | None = None, stamp: float | None = None) -> None:
        self.phase = phase
        self._phase_start = None if pose is None or stamp is None else (pose, stamp)

    def _halt(self, why: str) -> Command:
        self.phase, self.why = BlockPhase.STOPPED, why
        log.warning("block driving stopped: %s", why)
        return self._out(Command.stop(why))

    def _out(self, cmd: Command) -> Command:
        state = self.state
        reason = (
            state.text()
            if not cmd.reason or cmd.reason == state.why
            else (f"{state.text()}; {cmd.reason}")
        )
        out = bounded(self._shaped(cmd), self.control)
        return replace(out, reason=reason, block=state)

    def _shaped(self, cmd: Command) -> Command:
        """Within the acceleration limits from what went out before. Stops are never shaped
        (the next command ramps up from zero); in the row the planner has shaped its own."""
        stamp = self._stamp
        if cmd.is_stop:
            self.shaper.stopped(stamp)
            self.planner.shaper.stopped(stamp)
            return cmd
        if self.phase is not BlockPhase.FOLLOW_ROW or cmd.source is Source.ODOMETRY:
            lin, ang = self.shaper(cmd.linear_m_s, cmd.angular_rad_s, stamp)
            cmd = replace(cmd, linear_m_s=lin, angular_rad_s=ang)
        # Both shapers start the next command from what really went out (the follower caps
        # and replaces the planner's commands outside the row).
        self.shaper.went_out(cmd.linear_m_s, cmd.angular_rad_s, stamp)
        self.planner.shaper.went_out(cmd.linear_m_s, cmd.angular_rad_s, stamp)
        return cmd

    def _odometry(self, odom: object, stamp: float) -> tuple[str, Pose | None]:
        """(problem, pose): no odometry, a non-finite one, or a jump beyond the limits."""
        if odom is None:
            return "no odometry", None
        try:
            x, y, yaw = (float(v) for v in odom)  # type: ignore[attr-defined]
        except (TypeError, ValueError):
            return f"odometry unreadable: {odom!r}", None
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            return f"odometry not finite: ({x}, {y}, {yaw})", None
        pose = (x, y, yaw)
        if self._last is not None:
            (px, py, pyaw), pstamp = self._last
            dt = max(0.0, stamp - pstamp)
            moved = math.hypot(x - px, y - py)
            turned = abs(_wrap(yaw - pyaw))
            if moved > self.control.max_linear_m_s * dt + self.config.max_odom_jump_m:
                return f"odometry implausible: moved {moved:.2f} m in {dt:.2f} s", None
            if turned > self.control.max_angular_rad_s * dt + MAX_YAW_JUMP_RAD:
                return f"odometry implausible: turned {turned:.2f} rad in {dt:.2f} s", None
            self._along += moved
        self._last = (pose, stamp)
        return "", pose

    def _remember(self, pose: Pose) -> None:
        self._history.append((*pose, self._along))
        while self._history and self._along - self._history[0][3] > HEADING_WINDOW_M:
            self._history.popleft()

    def _heading(self, pose: Pose) -> float:
        """The lane's direction: the odometry's travel direction over the last metres."""
        if len(self._history) >= 2:
            x0, y0, _, a0 = self._history[0]
            if self._along - a0 > 0.5:
                return math.atan2(pose[1] - y0, pose[0] - x0)
        return pose[2]

    def _offset(self, pose: Pose) -> float:
        """The robot's offset left of its lane's centre line now (the last metres' lane
        estimates, carried along the lane's direction by odometry; 0 when never seen)."""
        if not self._offsets:
            return 0.0
        nx, ny = -math.sin(self._lane_yaw), math.cos(self._lane_yaw)  # left of the lane
        centre = np.median([x * nx + y * ny - off for x, y, off in self._offsets])
        return float(pose[0] * nx + pose[1] * ny - centre)
