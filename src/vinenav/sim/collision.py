"""Analytic collisions: the robot's rectangular footprint against the vineyard's circles and
the lane obstacles, from the same geometry the renderer draws."""

from __future__ import annotations

import math

import numpy as np

from vinenav.sim.robot import Pose2D
from vinenav.sim.vineyard import Obstacle, Vineyard

KINDS = ("canopy", "trunk", "post")


def _local(pose: Pose2D, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    dx, dy = x - pose.x, y - pose.y
    return c * dx + s * dy, -s * dx + c * dy


def rect_circle_distance(
    pose: Pose2D, length: float, width: float, cx: np.ndarray, cy: np.ndarray, r: np.ndarray
) -> np.ndarray:
    """Gap between the footprint (centred on ``pose``) and each circle; <= 0 is contact."""
    lx, ly = _local(pose, np.asarray(cx, float), np.asarray(cy, float))
    ex = np.maximum(np.abs(lx) - length / 2, 0.0)
    ey = np.maximum(np.abs(ly) - width / 2, 0.0)
    return np.hypot(ex, ey) - np.asarray(r, float)


def _rect_corners(x: float, y: float, yaw: float, hl: float, hw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    pts = np.array([[hl, hw], [hl, -hw], [-hl, -hw], [-hl, hw]])
    return np.stack([x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1]], 1)


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test for two convex polygons given by their corners."""
    for poly in (a, b):
        for i in range(len(poly)):
            edge = poly[(i + 1) % len(poly)] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def polygon_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance between two convex polygons (0 if they overlap)."""
    if _overlap(a, b):
        return 0.0
    best = math.inf
    for p, q in ((a, b), (b, a)):
        for pt in p:
            for i in range(len(q)):
                s0, s1 = q[i], q[(i + 1) % len(q)]
                d = s1 - s0
                t = float(np.clip((pt - s0) @ d / (d @ d), 0.0, 1.0))
                best = min(best, float(np.hypot(*(pt - (s0 + t * d)))))
    return best


class CollisionChecker:
    """Footprint queries against one vineyard; circles are bucketed by x for speed."""

    def __init__(self, vineyard: Vineyard, length_m: float, width_m: float) -> None:
        self.length = length_m
        self.width = width_m
        order = np.argsort(vineyard.circles[:, 0], kind="stable")
        self.circles = vineyard.circles[order]
        self.kinds = vineyard.circle_kind[order]
        self.obstacles = vineyard.obstacles
        self._reach = math.hypot(length_m, width_m) / 2 + float(
            self.circles[:, 2].max() if len(self.circles) else 0.0
        )

    def nearest_structure(self, pose: Pose2D) -> tuple[float, str]:
        """(gap in m, kind) of the nearest canopy / trunk / post; gap <= 0 is a collision."""
        lo = np.searchsorted(self.circles[:, 0], pose.x - self._reach)
        hi = np.searchsorted(self.circles[:, 0], pose.x + self._reach)
        if hi <= lo:
            return math.inf, ""
        c = self.circles[lo:hi]
        gaps = rect_circle_distance(pose, self.length, self.width, c[:, 0], c[:, 1], c[:, 2])
        i = int(np.argmin(gaps))
        return float(gaps[i]), KINDS[int(self.kinds[lo + i])]

    def obstacle_gap(self, pose: Pose2D, ob: Obstacle) -> float:
        if ob.kind == "person":
            return float(
                rect_circle_distance(
                    pose,
                    self.length,
                    self.width,
                    np.array([ob.x]),
                    np.array([ob.y]),
                    np.array([ob.size[0]]),
                )[0]
            )
        box = _rect_corners(ob.x, ob.y, 0.0, ob.size[0], ob.size[1])
        robot = _rect_corners(pose.x, pose.y, pose.yaw, self.length / 2, self.width / 2)
        return polygon_gap(robot, box)

    def nearest_obstacle(self, pose: Pose2D) -> float | None:
        """Gap to the nearest lane obstacle (m), None without obstacles."""
        if not self.obstacles:
            return None
        return min(self.obstacle_gap(pose, ob) for ob in self.obstacles)

    def check(self, pose: Pose2D) -> str:
        """What the footprint touches ('' if nothing): canopy, trunk, post or obstacle."""
        gap, kind = self.nearest_structure(pose)
        if gap <= 0:
            return kind
        ob = self.nearest_obstacle(pose)
        if ob is not None and ob <= 0:
            return "obstacle"
        return ""
