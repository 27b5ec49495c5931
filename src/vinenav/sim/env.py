"""A Gymnasium environment: a robot in a procedural vineyard row seen by a D435i.

``reset(seed=...)`` builds a new vineyard and start pose from the environment's one seeded
generator (``np_random``); ``step(action)`` drives the robot for one control period and
returns the next RGB-D observation with the ground truth in ``info``. The environment itself
is physics and truth only: it ends an episode (``terminated``) at the row end (success), on
a collision, or standing still in front of an obstacle. Everything else is put around it by
:mod:`vinenav.sim.wrappers` -- the sensor's imperfections, sunlight, the stall and time
limits, the episode recording -- and :func:`vinenav.sim.wrappers.make_env` composes the
default simulator.

An action is a :class:`~vinenav.core.types.Command` or ``[linear_m_s, angular_rad_s]``
(REP 103: angular > 0 turns left). The bare observation is the ideal render,
``{"rgb": HxWx3 uint8, "depth": HxW float32 metres (inf where nothing is hit)}``; sensor
layers (:class:`SensorLayer`) given to the environment change it, in order, between the
render and the observation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any, Protocol

import gymnasium
import numpy as np
from gymnasium import spaces

from vinenav.core.types import Command, Source
from vinenav.sim.camera import CameraPose, RgbdCamera, scaled
from vinenav.sim.collision import CollisionChecker
from vinenav.sim.config import SimConfig
from vinenav.sim.odometry import WheelOdometry
from vinenav.sim.robot import DiffDrive, Pose2D
from vinenav.sim.vineyard import Vineyard, generate

import mujoco  # noqa: E402  isort: skip  (vinenav.sim set MUJOCO_GL above)

#: Episode outcomes, stable names used in the JSON report.
ROW_END = "row_end"
COLLISION = "collision"
OBSTACLE_STOP = "obstacle_stop"
STALLED = "stalled"
TIMEOUT = "timeout"
#: A block world (``config.block.rows`` > 0): the last row of the serpentine is done.
BLOCK_DONE = "block_done"

_STILL_M_S = 1e-3
_OBSTACLE_NEAR_M = 2.0

Observation = dict[str, np.ndarray]


class SensorLayer(Protocol):
    """One imperfection of the camera, applied by the environment between render and observation.

    Layers draw from the environment's one generator at fixed points -- ``reset`` once per
    episode (after the vineyard, before the start pose), then per frame ``begin_frame`` for
    every layer, ``depth`` through every layer, ``rgb`` through every layer -- so a composed
    simulator replays exactly from its seed. ``begin_frame`` returns entries for ``info``.
    """

    def observation_space(self, space: spaces.Dict) -> spaces.Dict: ...

    def reset(self, rng: np.random.Generator, space: spaces.Dict) -> None: ...

    def begin_frame(self, rng: np.random.Generator) -> dict[str, Any]: ...

    def depth(self, depth: np.ndarray, rng: np.random.Generator) -> np.ndarray: ...

    def rgb(self, rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray: ...


def as_command(action: Command | Sequence[float] | np.ndarray) -> Command:
    """A :class:`Command` as it is, or ``[linear_m_s, angular_rad_s]`` as a command."""
    if isinstance(action, Command):
        return action
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    if a.shape != (2,):
        raise ValueError(
            f"an action is a Command or [linear_m_s, angular_rad_s], got shape {a.shape}"
        )
    return Command(float(a[0]), float(a[1]), Source.STOP, "action")


class VineyardEnv(gymnasium.Env[Observation, Any]):
    """See the module docstring."""

    #: ``rgb_array``: :meth:`render` is the colour image of the newest observation.
    metadata: dict[str, Any] = {
        "render_modes": ["rgb_array"],
        "render_fps": SimConfig().control_rate_hz,
    }

    def __init__(
        self,
        config: SimConfig | None = None,
        sensors: Sequence[SensorLayer] = (),
        render_mode: str | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode {render_mode!r} is not supported (supported: rgb_array or None)"
            )
        self.render_mode = render_mode
        self.config = config or SimConfig()
        self.metadata = {**self.metadata, "render_fps": self.config.control_rate_hz}
        self.sensors = tuple(sensors)
        self._last_rgb: np.ndarray | None = None
        self.dt = 1.0 / self.config.control_rate_hz
        cam_cfg = self.config.camera
        w = max(16, int(round(cam_cfg.color.width * self.config.image_scale)))
        h = max(16, int(round(cam_cfg.color.height * self.config.image_scale)))
        if self.config.image_scale != 1.0:
            cam_cfg = replace(
                cam_cfg, color=scaled(cam_cfg.color, w, h), depth=scaled(cam_cfg.depth, w, h)
            )
        self._cam_cfg = cam_cfg
        depth_hw = (h, w) if cam_cfg.aligned else (cam_cfg.depth.height, cam_cfg.depth.width)
        self.render_space = spaces.Dict(
            {
                "rgb": spaces.Box(0, 255, (h, w, 3), np.uint8),
                "depth": spaces.Box(0.0, np.inf, depth_hw, np.float32),
            }
        )
        space = self.render_space
        for layer in self.sensors:
            space = layer.observation_space(space)
        if self.block:
            # The wheel odometry's pose (x m, y m, yaw rad) in its own frame.
            odom = spaces.Box(-np.inf, np.inf, (3,), np.float64)
            space = spaces.Dict({**space.spaces, "odom": odom})
        self.observation_space = space  # type: ignore[assignment]
        rc = self.config.robot
        top = np.array([rc.max_linear_m_s, rc.max_angular_rad_s], dtype=np.float32)
        self.action_space = spaces.Box(-top, top, dtype=np.float32)
        self._camera: RgbdCamera | None = None
        self.vineyard: Vineyard | None = None
        self.robot: DiffDrive | None = None
        self._checker: CollisionChecker | None = None
        self._done = True
        self.time_s = 0.0
        self.steps = 0
        self.odometry: WheelOdometry | None = None
        self.rows_done: list[int] = []
        self._inside: tuple[int, int] | None = None

    @property
    def block(self) -> bool:
        """A block world (``config.block.rows`` > 0) rather than one row."""
        return self.config.block.rows > 0

    # --- episode ------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        """New vineyard and start pose. ``options``: ``vineyard`` (preset), ``obstacle``
        ('', 'person', 'box'), ``pose`` ((x, y, yaw) to start from)."""
        super().reset(seed=seed)
        opts = dict(options or {})
        unknown = set(opts) - {"vineyard", "obstacle", "pose"}
        if unknown:
            raise ValueError(
                f"unknown reset option {sorted(unknown)[0]!r} (known: obstacle, pose, vineyard)"
            )
        cfg, cam_cfg = self.config, self._cam_cfg
        rng = self.np_random
        preset = str(opts.get("vineyard", cfg.vineyard))
        obstacle = str(opts.get("obstacle", cfg.obstacle))
        length = cfg.row_length_m if cfg.row_length_m > 0 else float(rng.uniform(20.0, 30.0))
        w, h = cam_cfg.color.width, cam_cfg.color.height
        vy = generate(
            preset,
            int(rng.integers(0, 2**31 - 1)),
            length_m=length,
            rows_per_side=cfg.rows_per_side,
            obstacle=obstacle or None,
            obstacle_offset_m=cfg.obstacle_offset_m,
            offscreen=(max(w, cam_cfg.depth.width), max(h, cam_cfg.depth.height)),
            shadows=cfg.shadows,
            lanes=cfg.block.lanes if self.block else 1,
            side=cfg.block.side if self.block else 1,
            headland_m=cfg.block.headland_m if self.block else 0.0,
        )
        self.close()
        self.vineyard = vy
        self._camera = RgbdCamera(mujoco.MjModel.from_xml_string(vy.xml), cam_cfg)
        self._checker = CollisionChecker(vy, cfg.robot.length_m, cfg.robot.width_m)
        # The sensor draws its episode (exposure, noise) before the start pose, always.
        for layer in self.sensors:
            layer.reset(rng, self.render_space)
        start = self._start_pose(opts.get("pose"))
        self.robot = DiffDrive(cfg.robot, start, self.dt)
        self.odometry = WheelOdometry(cfg.odometry, start, vy.seed)
        self.rows_done = []
        self._inside = None
        self._track(start)
        self.time_s = 0.0
        self.steps = 0
        self._still_s = 0.0
        self._min_obstacle_gap = math.inf
        self._done = False
        obs, extra = self._observe()
        return obs, self._info(extra, "", None)

    def _start_pose(self, pose: Any) -> Pose2D:
        vy, cfg = self.vineyard, self.config
        assert vy is not None and self._checker is not None
        if pose is not None:
            x, y, yaw = (float(v) for v in pose)
            return Pose2D(x, y, yaw)
        x = min(cfg.start_x_m, vy.length_m / 2)
        for attempt in range(20):
            shrink = 1.0 - attempt / 20  # the narrowest presets may not fit the widest draws
            off = float(self.np_random.uniform(-1, 1)) * cfg.start_offset_m * shrink
            err = math.radians(
                float(self.np_random.uniform(-1, 1)) * cfg.start_heading_deg * shrink
            )
            p = Pose2D(x, float(vy.centerline_y(x)) + off, float(vy.centerline_heading(x)) + err)
            if self._checker.check(p) == "":
                return p
        return Pose2D(x, float(vy.centerline_y(x)), float(vy.centerline_heading(x)))

    def step(
        self, action: Command | np.ndarray
    ) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Apply the action for one control period; Gymnasium's 5-tuple (never truncates)."""
        if self._done or self.robot is None or self.vineyard is None or self._checker is None:
            raise RuntimeError("the episode is over (or never started): call reset() first")
        command = as_command(action)
        vy, cfg = self.vineyard, self.config
        x_before = self.robot.pose.x
        pose = self.robot.step(command.linear_m_s, command.angular_rad_s)
        assert self.odometry is not None
        self.odometry.step(*self.robot.velocity, self.dt)
        self._track(pose)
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
        terminated = False
        if hit:
            outcome, terminated = COLLISION, True
        elif (
            self.block
            and len(self.rows_done) >= cfg.block.rows
            and (cfg.block.end == "last_row" or still)
        ):
            outcome, terminated = BLOCK_DONE, True
        elif not self.block and vy.length_m - pose.x <= cfg.row_end_margin_m:
            outcome, terminated = ROW_END, True
        elif gap is not None and gap < _OBSTACLE_NEAR_M and self._still_s >= cfg.obstacle_stop_s:
            outcome, terminated = OBSTACLE_STOP, True
        self._done = terminated
        obs, extra = self._observe()
        reward = (pose.x - x_before) - (10.0 if hit else 0.0)
        return obs, reward, terminated, False, self._info(extra, outcome, hit or None, gap)

    def _track(self, pose: Pose2D) -> None:
        """The ground truth of the block: a lane entered at one end and left at the other is
        a row completed (its index appended to :attr:`rows_done`)."""
        vy = self.vineyard
        assert vy is not None
        inside = 0.0 <= pose.x <= vy.length_m
        if inside and self._inside is None:
            lane, _ = vy.lane_of(pose.x, pose.y)
            self._inside = (lane, 0 if pose.x < vy.length_m / 2 else 1)
        elif not inside and self._inside is not None:
            lane, entered = self._inside
            if (1 if pose.x > vy.length_m else 0) != entered:
                self.rows_done.append(lane)
            self._inside = None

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

    def _observe(self) -> tuple[Observation, dict[str, Any]]:
        assert self._camera is not None and self.robot is not None
        rng = self.np_random
        rgb, depth = self._camera.render(self.camera_pose(self.robot.pose))
        assert depth is not None
        extra: dict[str, Any] = {}
        for layer in self.sensors:
            extra.update(layer.begin_frame(rng))
        for layer in self.sensors:
            depth = layer.depth(depth, rng)
        for layer in self.sensors:
            rgb = layer.rgb(rgb, rng)
        self._last_rgb = rgb
        obs = {"rgb": rgb, "depth": depth}
        if self.block:
            assert self.odometry is not None
            obs["odom"] = np.array(self.odometry.as_tuple(), dtype=np.float64)
        return obs, extra

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """With ``render_mode="rgb_array"``: a copy of the newest observation's colour image
        (HxWx3 uint8, what the robot's camera saw); None without a render mode."""
        if self.render_mode is None:
            return None
        if self._last_rgb is None:
            raise RuntimeError("nothing to render: call reset() first")
        return self._last_rgb.copy()

    def _info(
        self,
        extra: dict[str, Any],
        outcome: str,
        collision: str | None,
        gap: float | None = None,
    ) -> dict[str, Any]:
        vy, robot = self.vineyard, self.robot
        assert vy is not None and robot is not None
        p = robot.pose
        lane, off = vy.lane_of(p.x, p.y)
        head = vy.heading_error(p.x, p.yaw)
        if self.block:  # either way along the lane
            head = (
                head if abs(head) <= math.pi / 2 else math.atan2(-math.sin(head), -math.cos(head))
            )
        odom = self.odometry.as_tuple() if self.odometry is not None else None
        return {
            "pose": (p.x, p.y, p.yaw),
            "odom": odom,
            "lane": lane,
            "rows_done": list(self.rows_done),
            "row_spacing_m": vy.spacing_m,
            "lateral_offset_m": off if self.block else vy.lateral_offset(p.x, p.y),
            "heading_error_rad": head,
            "distance_to_row_end_m": vy.length_m - p.x,
            "row_length_m": vy.length_m,
            "collision": collision,
            "obstacle_gap_m": gap,
            "velocity": robot.velocity,
            "still_s": self._still_s,
            "time_s": self.time_s,
            "step": self.steps,
            "outcome": outcome,
            **extra,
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
