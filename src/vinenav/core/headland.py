"""The headland turn's geometry and the path follower that drives it on wheel odometry.

Local frame of a turn: the origin is the exit pose (past the row end, on the lane's line),
x along the lane out of the row, y to the left (REP 103). The next lane's centre is the
line y = ``lateral_m`` (k row spacings over, less the robot's own offset from its lane
centre); the turn ends on it heading back (-x), just outside the row ends (x = -exit_m).

Three shapes, the first that fits:

- **u-turn**: a half circle of radius |lateral|/2, when that is at least the tightest turn
  (``min_turn_radius_m``) and fits the headland;
- **flat**: two quarter circles of the largest radius the headland allows and a straight
  between them (a wide skip in a shallow headland);
- **bulb**: when |lateral|/2 is tighter than the robot turns: away by alpha, round by
  pi + 2 alpha, away by alpha, all at the tightest radius r, with
  cos(alpha) = (|lateral| / (2 r) + 1) / 2; it reaches 2 r sin(alpha) + r into the headland.

A shape that does not fit the headland (less ``edge_margin_m`` and the footprint) is a
reason, never a path. :class:`PathFollower` drives a path by pure pursuit within the speed
limits: the speed drops where the curvature asks for more than the angular limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vinenav.core.settings import BlockConfig

#: (x_m, y_m, yaw_rad) in the odometry frame.
Pose = tuple[float, float, float]
#: The footprint's reach from its centre (Jackal 0.508 x 0.430 m: half diagonal + margin).
FOOTPRINT_REACH_M = 0.35
#: The turn ends this far outside the next row's ends (its front then at the canopy ends).
ENTRY_GAP_M = 0.3
_STEP_M = 0.05


@dataclass(frozen=True)
class TurnPlan:
    """A headland turn: its shape, radius, depth into the headland (m beyond the exit point)
    and the path in the odometry frame ((N, 2) points, 5 cm apart)."""

    kind: str
    radius_m: float
    depth_m: float
    points: np.ndarray
    lateral_m: float

    @property
    def length_m(self) -> float:
        return float(np.sum(np.hypot(*np.diff(self.points, axis=0).T)))


def _arc(cx: float, cy: float, r: float, a0: float, a1: float) -> np.ndarray:
    n = max(2, int(math.ceil(abs(a1 - a0) * r / _STEP_M)) + 1)
    a = np.linspace(a0, a1, n)
    return np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], axis=1)


def _line(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    n = max(2, int(math.ceil(math.hypot(x1 - x0, y1 - y0) / _STEP_M)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return np.array([x0, y0]) + t * np.array([x1 - x0, y1 - y0])


def _join(*parts: np.ndarray) -> np.ndarray:
    """The parts end to end, without repeated points (a zero-length straight)."""
    pts = np.concatenate(parts, axis=0)
    keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > 1e-9])
    return pts[keep]


def turn_shape(lateral_m: float, cfg: BlockConfig) -> tuple[str, float, float, np.ndarray] | str:
    """(kind, radius, depth, local points) of the turn to ``lateral_m`` (left positive), or
    why none fits the headland."""
    a = abs(lateral_m)
    if a < 0.5:
        return f"the next lane is {lateral_m:+.2f} m over: too close to turn into"
    room = cfg.headland_m - cfg.exit_m - cfg.edge_margin_m - FOOTPRINT_REACH_M
    r_min = cfg.min_turn_radius_m
    back = -(cfg.exit_m - ENTRY_GAP_M)
    if a / 2 >= r_min and a / 2 <= room:
        kind, r = "u-turn", a / 2
    elif a / 2 > room and room >= max(r_min, 0.2):
        kind, r = "flat", room
    elif a / 2 < r_min:
        kind, r = "bulb", r_min
    else:
        return (
            f"headland {cfg.headland_m:.1f} m too shallow: the turn needs "
            f"{cfg.exit_m + max(r_min, 0.2) + cfg.edge_margin_m + FOOTPRINT_REACH_M:.1f} m"
        )
    if kind == "bulb":
        alpha = math.acos(min(1.0, (a / (2 * r) + 1.0) / 2.0))
        depth = 2 * r * math.sin(alpha) + r
        if depth > room:
            return (
                f"headland {cfg.headland_m:.1f} m too shallow for a bulb turn reaching "
                f"{depth:.1f} m beyond the exit (tightest radius {r:.2f} m)"
            )
        c2 = (2 * r * math.sin(alpha), a / 2)
        pts = _join(
            _arc(0.0, -r, r, math.pi / 2, math.pi / 2 - alpha),
            _arc(c2[0], c2[1], r, -math.pi / 2 - alpha, math.pi / 2 + alpha),
            _arc(0.0, a + r, r, -math.pi / 2 + alpha, -math.pi / 2),
            _line(0.0, a, back, a),
        )
    else:
        depth = r
        pts = _join(
            _arc(0.0, r, r, -math.pi / 2, 0.0),
            _line(r, r, r, a - r),
            _arc(0.0, a - r, r, 0.0, math.pi / 2),
            _line(0.0, a, back, a),
        )
    if lateral_m < 0:
        pts = pts * np.array([1.0, -1.0])
    return kind, r, depth, pts


def plan_turn(exit_pose: Pose, lateral_m: float, cfg: BlockConfig) -> TurnPlan | str:
    """The turn from ``exit_pose`` (odometry; its yaw the lane's direction out of the row)
    to the lane ``lateral_m`` to the left (negative: right), or why there is none."""
    shape = turn_shape(lateral_m, cfg)
    if isinstance(shape, str):
        return shape
    kind, r, depth, local = shape
    x, y, yaw = exit_pose
    c, s = math.cos(yaw), math.sin(yaw)
    world = np.stack(
        [x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1]], 1
    )
    return TurnPlan(kind, r, depth, world, lateral_m)


def straight(start: Pose, yaw: float, length_m: float) -> np.ndarray:
    """Points of a straight path from ``start`` along ``yaw`` (the exit, the entry)."""
    x, y, _ = start
    return _line(x, y, x + length_m * math.cos(yaw), y + length_m * math.sin(yaw))


class PathFollower:
    """Pure pursuit along ``points`` (odometry frame) at ``speed_m_s``, within
    ``max_linear_m_s`` / ``max_angular_rad_s``: where the curvature towards the look-ahead
    point asks for more than the angular limit, the speed drops so that the robot still
    drives the arc; a target behind the robot turns it on the spot."""

    def __init__(
        self,
        points: np.ndarray,
        speed_m_s: float,
        max_linear_m_s: float,
        max_angular_rad_s: float,
        lookahead_m: float,
    ) -> None:
        if len(points) < 2:
            raise ValueError("a path needs at least two points")
        self.points = np.asarray(points, dtype=np.float64)
        self.speed = min(speed_m_s, max_linear_m_s)
        self.max_angular = max_angular_rad_s
        self.lookahead = lookahead_m
        self.index = 0
        seg = np.hypot(*np.diff(self.points, axis=0).T)
        self._along = np.concatenate([[0.0], np.cumsum(seg)])

    @property
    def remaining_m(self) -> float:
        return float(self._along[-1] - self._along[self.index])

    def done(self, pose: Pose) -> bool:
        """The end is reached: the nearest point is the last, or the robot has passed it."""
        end, prev = self.points[-1], self.points[-2]
        direction = end - prev
        passed = float(np.dot(np.array(pose[:2]) - end, direction)) >= 0.0
        return self.index >= len(self.points) - 1 or (self.remaining_m < 0.3 and passed)

    def step(self, pose: Pose) -> tuple[float, float]:
        """(linear, angular) towards the look-ahead point from ``pose``."""
        x, y, yaw = pose
        window = self.points[self.index : self.index + 60]
        d = np.hypot(window[:, 0] - x, window[:, 1] - y)
        self.index += int(np.argmin(d))
        ahead = self.points[self.index :]
        dist = np.hypot(ahead[:, 0] - x, ahead[:, 1] - y)
        beyond = np.nonzero(dist >= self.lookahead)[0]
        tx, ty = ahead[int(beyond[0])] if beyond.size else ahead[-1]
        c, s = math.cos(yaw), math.sin(yaw)
        lx, ly = c * (tx - x) + s * (ty - y), -s * (tx - x) + c * (ty - y)
        ld2 = lx * lx + ly * ly
        if ld2 < 1e-6:
            return 0.0, 0.0
        if lx <= 0.0 and abs(math.atan2(ly, lx)) > math.pi / 2:
            return 0.0, math.copysign(self.max_angular, ly if ly != 0 else 1.0)
        kappa = 2.0 * ly / ld2
        v = self.speed
        w = v * kappa
        if abs(w) > self.max_angular:
            v = self.max_angular / abs(kappa)
            w = math.copysign(self.max_angular, kappa)
        return v, w
