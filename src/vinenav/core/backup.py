"""What the CNN backup knows of the lane beyond one RGB frame, and its steering law.

The network (and the geometric cue) see the row's bearing in one colour frame: a noisy
measurement (the bundled model's bearing error has a median of ~5 deg but a long tail), and
nothing about the lateral offset. The depth path measured both until the moment it lost its
window. :class:`LaneMemory` keeps them:

- the robot's heading to the row ``psi`` (REP 103: > 0 the robot points left of the row, so
  the row's bearing is ``-psi``) and its offset ``e`` from the lane centre (> 0 left of it,
  as ``Command.lateral_m``), taken from the last depth command that measured them;
- carried forward by dead reckoning on the commands the planner itself sent (``psi += w dt``,
  ``e += v sin(psi) dt``): no odometry is needed, and the error this accumulates (wheel slip,
  the robot's lag behind its commands) is why the offset's weight decays with the time since
  the depth layer last saw the lane (``cnn.lateral_memory_s``);
- each backup frame blends the predicted heading with the measured bearing
  (``cnn.bearing_filter``: the measurement's weight; 1 = the raw bearing).

The steering law: ``w = -k_b psi - k_e exp(-age / T) e`` (``cnn.bearing_gain_rad_s_per_rad``,
``cnn.lateral_gain_rad_s_per_m``, ``cnn.lateral_memory_s``), within ``cnn.max_angular_rad_s``.

Which frames are a row at all (:func:`row_gate`): with ``cnn.gate`` adjacent, the mass of the
two neighbouring classes the view lies between, not the top class alone; a view at the
class boundary splits its probability between center and a side but is still a row. Frames
that fail the gate may keep steering on the carried heading for ``cnn.hold_s`` after the last
one that passed (:meth:`LaneMemory.hold`).
numpy-free, no ROS: part of the robot runtime.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from vinenav.core.settings import CnnControlConfig
from vinenav.core.types import Command, Source

#: A gap between two frames longer than this (a pause, a dropped stream) ends the memory:
#: the robot may have been moved, and the commands say nothing of that time.
MAX_GAP_S = 1.0
#: The offset is forgotten once its weight exp(-age / T) is below this.
MIN_WEIGHT = 0.05
#: Offsets beyond this (a lane is a few metres wide) are measurement errors: clipped.
MAX_OFFSET_M = 5.0
#: A row seen in the frame lies within +-90 deg of the axis: headings are kept within it.
MAX_HEADING_RAD = 0.5 * math.pi


@dataclass(frozen=True)
class RowGate:
    """Whether a backup frame is a row to drive on, and the figure it was judged by."""

    passed: bool
    value: float
    threshold: float
    #: "top": the top class's probability; "row": the adjacent pair's mass.
    kind: str


def adjacent_mass(probabilities: Sequence[float]) -> float:
    """max(left + center, center + right) of probabilities over (left, center, right): how
    much of the mass says the camera looks along the row or beside it on one side (uniform:
    2/3; all on center or one side: 1; split between the two sides: as low as 1/2)."""
    left, center, right = (float(p) for p in probabilities)
    return max(left + center, center + right)


def row_gate(probabilities: Sequence[float], cnn: CnnControlConfig, proportional: bool) -> RowGate:
    """The backup's gate: the adjacent mass against ``cnn.min_adjacent_mass`` when steering
    proportionally with ``cnn.gate`` adjacent; else the top class against
    ``cnn.min_confidence`` (the class commands need the class itself)."""
    if proportional and cnn.gate == "adjacent":
        mass = adjacent_mass(probabilities)
        return RowGate(mass >= cnn.min_adjacent_mass, mass, cnn.min_adjacent_mass, "row")
    top = max(float(p) for p in probabilities)
    return RowGate(top >= cnn.min_confidence, top, cnn.min_confidence, "top")


def _blend(state: float | None, measured: float, weight: float) -> float:
    """``state`` moved ``weight`` of the way to ``measured`` (the measurement with no state)."""
    return measured if state is None else state + weight * (measured - state)


def _heading(value: float) -> float:
    return min(max(value, -MAX_HEADING_RAD), MAX_HEADING_RAD)


@dataclass(frozen=True)
class BackupSteer:
    """One backup command's angular velocity and what it came from (for the reason)."""

    angular_rad_s: float
    heading_rad: float
    lateral_m: float | None
    lateral_weight: float


class LaneMemory:
    """The heading and lateral offset, dead-reckoned on the planner's own commands."""

    def __init__(self, depth_filter: float = 1.0) -> None:
        #: Weight of each depth frame's heading and offset against the carried ones.
        self.depth_filter = depth_filter
        self.reset()

    def reset(self) -> None:
        self.heading_rad: float | None = None
        self.lateral_m: float | None = None
        self.lateral_stamp_s: float | None = None
        self.stamp_s: float | None = None
        #: The stamp of the last frame that was a row (a depth command, or a backup frame
        #: that passed the gate): the hold counts from it.
        self.row_stamp_s: float | None = None
        self._linear_m_s = 0.0
        self._angular_rad_s = 0.0

    def advance(self, stamp_s: float) -> None:
        """Carry the state to ``stamp_s`` with the last command sent (before planning)."""
        last, self.stamp_s = self.stamp_s, stamp_s
        if last is None:
            return
        dt = stamp_s - last
        if not 0.0 <= dt <= MAX_GAP_S:
            self.heading_rad = self.lateral_m = self.lateral_stamp_s = None
            self.row_stamp_s = None
            return
        if self.heading_rad is None:
            return
        turned = self._angular_rad_s * dt
        if self.lateral_m is not None:
            # The mean heading over the step (exact for a constant turn rate to 2nd order).
            mid = self.heading_rad + 0.5 * turned
            self.lateral_m += self._linear_m_s * math.sin(mid) * dt
        self.heading_rad = _heading(self.heading_rad + turned)

    def observe(self, cmd: Command) -> None:
        """The command sent at the current stamp: the next :meth:`advance` integrates it;
        a depth command's measured heading and offset replace the dead-reckoned ones."""
        self._linear_m_s = cmd.linear_m_s
        self._angular_rad_s = cmd.angular_rad_s
        if cmd.source != Source.DEPTH:
            return
        self.row_stamp_s = self.stamp_s
        if cmd.heading_rad is not None and math.isfinite(cmd.heading_rad):
            measured = _heading(-cmd.heading_rad)  # row end left: the robot points right
            self.heading_rad = _heading(_blend(self.heading_rad, measured, self.depth_filter))
        if cmd.lateral_m is not None and math.isfinite(cmd.lateral_m):
            measured = min(max(cmd.lateral_m, -MAX_OFFSET_M), MAX_OFFSET_M)
            self.lateral_m = _blend(self.lateral_m, measured, self.depth_filter)
            self.lateral_stamp_s = self.stamp_s

    def lateral_weight(self, memory_s: float) -> float:
        """exp(-age / memory_s) of the depth layer's last offset (0: none)."""
        if self.lateral_m is None or self.lateral_stamp_s is None or self.stamp_s is None:
            return 0.0
        age = max(0.0, self.stamp_s - self.lateral_stamp_s)
        weight = math.exp(-age / memory_s)
        if weight < MIN_WEIGHT:
            self.lateral_m = self.lateral_stamp_s = None
            return 0.0
        return weight

    def steer(self, bearing_rad: float, cnn: CnnControlConfig) -> BackupSteer:
        """Blend the measured row bearing into the heading and steer on heading and offset."""
        measured = _heading(-bearing_rad) if math.isfinite(bearing_rad) else 0.0
        if self.heading_rad is None:
            heading = measured
        else:
            heading = self.heading_rad + cnn.bearing_filter * (measured - self.heading_rad)
        heading = _heading(heading)
        self.heading_rad = heading
        self.row_stamp_s = self.stamp_s
        return self._law(heading, cnn)

    def held_s(self) -> float | None:
        """Seconds since the last row frame (None: none since the last reset or gap)."""
        if self.row_stamp_s is None or self.stamp_s is None:
            return None
        return max(0.0, self.stamp_s - self.row_stamp_s)

    def hold(self, cnn: CnnControlConfig) -> BackupSteer | None:
        """The steering law on the carried heading alone (no new bearing) while the last row
        frame is at most ``cnn.hold_s`` old; None when there is nothing to hold (no heading,
        no row frame, too old, or ``hold_s`` 0)."""
        age = self.held_s()
        if self.heading_rad is None or age is None or age > cnn.hold_s or cnn.hold_s <= 0.0:
            return None
        return self._law(self.heading_rad, cnn)

    def _law(self, heading: float, cnn: CnnControlConfig) -> BackupSteer:
        weight = self.lateral_weight(cnn.lateral_memory_s)
        ang = -cnn.bearing_gain_rad_s_per_rad * heading
        lateral = self.lateral_m if weight > 0.0 else None
        if lateral is not None:
            ang -= cnn.lateral_gain_rad_s_per_m * weight * lateral
        limit = cnn.max_angular_rad_s
        ang = min(max(ang, -limit), limit)
        return BackupSteer(ang, heading, lateral, weight)
