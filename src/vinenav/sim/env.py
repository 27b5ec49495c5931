"""A Gymnasium-style environment: a robot in a procedural vineyard row seen by a D435i.

``reset(seed=...)`` builds a new vineyard and start pose from the environment's one seeded
generator; ``step(command)`` drives the robot for one control period and returns the next
RGB-D observation with the ground truth in ``info``. Episodes end at the row end (success),
on a collision, standing still in front of an obstacle, standing still anywhere too long,
or at the timeout.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from vinenav.core.types import Command
from vinenav.sim.camera import CameraPose, RgbdCamera, scaled
from vinenav.sim.collision import CollisionChecker
from vinenav.sim.config import SimConfig
from vinenav.sim.robot import DiffDrive, Pose2D
from vinenav.sim.sensor import ColorJitter, NoisePool, Sunlight, apply_depth, apply_rgb, glare
from vinenav.sim.vineyard import Vineyard, generate

import mujoco  # noqa: E402  isort: skip  (vinenav.sim set MUJOCO_GL above)

#: Episode outcomes, stable names used in the JSON report.
ROW_END = "row_end"
COLLISION = "collision"
OBSTACLE_STOP = "obstacle_stop"
STALLED = "stalled"
TIMEOUT = "timeout"

_STILL_M_S = 1e-3
_STALL_S = 5.0  # standing still this long without an obstacle ahead ends the episode
_OBSTACLE_NEAR_M = 2.0


class VineyardEnv:
    """See the module docstring; ``obs = {"rgb": HxWx3 uint8, "depth": HxW uint16 mm}``."""

    def __init__(self, config: SimConfig | None = None) -> None:
        self.config = config or SimConfig()
        self.dt = 1.0 / self.config.control_rate_hz
        self._rng = np.random.default_rng()
        self._camera: RgbdCamera | None = None
        self.vineyard: Vineyard | None = None
        self.robot: DiffDrive | None = None
        self._checker: CollisionChecker | None = None
        self._done = True
        self.time_s = 0.0
        self.steps = 0

    # --- episode ------------------------------------------------------------------------
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """New vineyard and start pose. ``options``: ``vineyard`` (preset), ``obstacle``
        ('', 'person', 'box'), ``pose`` ((x, y, yaw) to start from)."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        opts = dict(options or {})
        unknown = set(opts) - {"vineyard", "obstacle", "pose"}
        if unknown:
            raise ValueError(
                f"unknown reset option {sorted(unknown)[0]!r} (known: obstacle, pose, vineyard)"
            )
        cfg = self.config
        rng = self._rng
        preset = str(opts.get("vineyard", cfg.vineyard))
        obstacle = str(opts.get("obstacle", cfg.obstacle))
        length = cfg.row_length_m if cfg.row_length_m > 0 else float(rng.uniform(20.0, 30.0))
        cam_cfg = cfg.camera
        w = max(16, int(round(cam_cfg.color.width * cfg.image_scale)))
        h = max(16, int(round(cam_cfg.color.height * cfg.image_scale)))
        if cfg.image_scale != 1.0:
            cam_cfg = replace(
                cam_cfg,
                color=scaled(cam_cfg.color, w, h),
                depth=scaled(cam_cfg.depth, w, h),
            )
        vy = generate(
            preset,
            int(rng.integers(0, 2**31 - 1)),
            length_m=length,
            rows_per_side=cfg.rows_per_side,
            obstacle=obstacle or None,
            obstacle_offset_m=cfg.obstacle_offset_m,
            offscreen=(max(w, cam_cfg.depth.width), max(h, cam_cfg.depth.height)),
            shadows=cfg.shadows,
        )
        self.close()
        self.vineyard = vy
        self._camera = RgbdCamera(mujoco.MjModel.from_xml_string(vy.xml), cam_cfg)
        self._checker = CollisionChecker(vy, cfg.robot.length_m, cfg.robot.width_m)
        self._jitter = ColorJitter.draw(rng, cfg.sensor)
        self._sunlight = Sunlight(cfg.sensor)
        self._rgb_pool = NoisePool(rng, (h, w, 3))
        self._depth_pool = NoisePool(
            rng, (cam_cfg.depth.height, cam_cfg.depth.width) if not cam_cfg.aligned else (h, w)
        )
        start = self._start_pose(opts.get("pose"))
        self.robot = DiffDrive(cfg.robot, start, self.dt)
        self.time_s = 0.0
        self.steps = 0
        self._still_s = 0.0
        self._min_obstacle_gap = math.inf
        self._done = False
        obs, washed = self._observe()
        return obs, self._info(washed, "", None)

    def _start_pose(self, pose: Any) -> Pose2D:
        vy, cfg = self.vineyard, self.config
        assert vy is not None and self._checker is not None
        if pose is not None:
            x, y, yaw = (float(v) for v in pose)
            return Pose2D(x, y, yaw)
        x = min(cfg.start_x_m, vy.length_m / 2)
        for attempt in range(20):
            shrink = 1.0 - attempt / 20  # the narrowest presets may not fit the widest draws
            off = float(self._rng.uniform(-1, 1)) * cfg.start_offset_m * shrink
            err = math.radians(float(self._rng.uniform(-1, 1)) * cfg.start_heading_deg * shrink)
            p = Pose2D(x, float(vy.centerline_y(x)) + off, float(vy.centerline_heading(x)) + err)
            if self._checker.check(p) == "":
                return p
        return Pose2D(x, float(vy.centerline_y(x)), float(vy.centerline_heading(x)))

    def step(
        self, command: Command
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Apply ``command`` for one control period; Gymnasium's 5-tuple."""
        if self._done or self.robot is None or self.vineyard is None or self._checker is None:
            raise RuntimeError("the episode is over (or never started): call reset() first")
        vy, cfg = self.vineyard, self.config
        x_before = self.robot.pose.x
        pose = self.robot.step(command.linear_m_s, command.angular_rad_s)
        self.time_s += self.dt
        self.steps += 1
        hit = self._checker.check(pose)
        gap = self._checker.nearest_obstacle(pose)
        if gap is not None:
            self._min_obstacle_gap = min(self._min_obstacle_gap, gap)
        still = (
            abs(self.robot.velocity[0]) < _STILL_M_S and abs(self.robot.velocity[1]) < _STILL_M_S
        )
        self._still_s = self._still_s + self.dt if still else 0.0
        outcome = ""
        terminated = truncated = False
        if hit:
            outcome, terminated = COLLISION, True
        elif vy.length_m - pose.x <= cfg.row_end_margin_m:
            outcome, terminated = ROW_END, True
        elif gap is not None and gap < _OBSTACLE_NEAR_M and self._still_s >= cfg.obstacle_stop_s:
            outcome, terminated = OBSTACLE_STOP, True
        elif self._still_s >= _STALL_S:
            outcome, truncated = STALLED, True
        elif self.time_s >= cfg.timeout_s(vy.length_m) - 1e-9:
            outcome, truncated = TIMEOUT, True
        self._done = terminated or truncated
        obs, washed = self._observe()
        reward = (pose.x - x_before) - (10.0 if hit else 0.0)
        return obs, reward, terminated, truncated, self._info(washed, outcome, hit or None, gap)

    # --- sensing ------------------------------------------------------------------------
    def camera_pose(self, pose: Pose2D) -> CameraPose:
        vy, mount = self.vineyard, self.config.camera.mount
        assert vy is not None
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        x = pose.x + mount.forward_m * c - mount.lateral_m * s
        y = pose.y + mount.forward_m * s + mount.lateral_m * c
        pitch = math.radians(mount.pitch_deg) + math.atan(vy.slope * c)
        roll = math.radians(mount.roll_deg)
        return CameraPose(x, y, vy.ground_z(x) + mount.height_m, pose.yaw, pitch, roll)

    def _observe(self) -> tuple[dict[str, np.ndarray], bool]:
        assert self._camera is not None and self.robot is not None
        rng, sensor = self._rng, self.config.sensor
        rgb, depth_m = self._camera.render(self.camera_pose(self.robot.pose))
        assert depth_m is not None
        washed = self._sunlight.step(rng)
        depth = apply_depth(
            depth_m, rng, sensor, self.config.camera.max_depth_mm, washed, self._depth_pool
        )
        rgb = apply_rgb(rgb, rng, sensor, self._jitter, self._rgb_pool)
        if washed:
            rgb = glare(rgb, rng, 0.35)
        return {"rgb": rgb, "depth": depth}, washed

    def _info(
        self, washed: bool, outcome: str, collision: str | None, gap: float | None = None
    ) -> dict[str, Any]:
        vy, robot = self.vineyard, self.robot
        assert vy is not None and robot is not None
        p = robot.pose
        return {
            "pose": (p.x, p.y, p.yaw),
            "lateral_offset_m": vy.lateral_offset(p.x, p.y),
            "heading_error_rad": vy.heading_error(p.x, p.yaw),
            "distance_to_row_end_m": vy.length_m - p.x,
            "collision": collision,
            "obstacle_gap_m": gap,
            "sunlight": washed,
            "velocity": robot.velocity,
            "time_s": self.time_s,
            "step": self.steps,
            "outcome": outcome,
        }

    @property
    def min_obstacle_gap_m(self) -> float | None:
        """Closest the footprint came to an obstacle this episode (None without one)."""
        if self._checker is None or not self._checker.obstacles:
            return None
        return self._min_obstacle_gap

    def close(self) -> None:
        if self._camera is not None:
            self._camera.close()
            self._camera = None

    def __enter__(self) -> VineyardEnv:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()
