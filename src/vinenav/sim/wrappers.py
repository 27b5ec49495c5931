"""What is put around the bare :class:`~vinenav.sim.env.VineyardEnv`, one job each.

Sensor layers (the environment applies them between its render and the observation):

- :class:`SensorModel` -- the D435i's imperfections: depth noise growing with distance,
  invalid pixels, the minimum range, metres to uint16 millimetres; RGB exposure, white
  balance and pixel noise.
- :class:`Sunlight` -- bursts of sunlight washing out the depth (whole frame or a region)
  with glare on the colour image; reports ``info["sunlight"]``.

They are layers rather than Gymnasium wrappers because they draw from the episode's one
generator at points inside the environment's step (the exposure and noise pools before the
start pose; the washout between the depth noise and the colour noise); drawn from outside,
every seeded episode would change.

Gymnasium wrappers (put around the environment; the recorder outermost):

- :class:`StallLimit` -- standing still too long without an obstacle ahead truncates.
- :class:`TimeLimit` -- the episode's simulated time runs out: truncates.
- :class:`EpisodeRecorder` -- keeps every episode as an :class:`EpisodeLog`.

:func:`make_env` composes the default simulator that ``vinenav sim``, ``vinenav run --source
sim`` and field learning drive.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, SupportsFloat

import cv2
import gymnasium
import numpy as np
from gymnasium import spaces

from vinenav.core.types import Command
from vinenav.sim.config import SimConfig
from vinenav.sim.env import STALLED, TIMEOUT, Observation, VineyardEnv, as_command
from vinenav.sim.sensor import (
    ColorJitter,
    NoisePool,
    SensorConfig,
    SunlightBursts,
    apply_depth,
    apply_rgb,
    glare,
    wash_out,
)
from vinenav.sim.vineyard import Vineyard

Step = tuple[Observation, SupportsFloat, bool, bool, dict[str, Any]]


# --- sensor layers ----------------------------------------------------------------------
class SensorModel:
    """Ideal render to what a D435i gives: uint16 mm depth with noise and holes, jittered RGB."""

    def __init__(self, config: SensorConfig, max_depth_mm: int) -> None:
        self.config = config
        self.max_depth_mm = max_depth_mm
        self._jitter: ColorJitter | None = None
        self._rgb_pool: NoisePool | None = None
        self._depth_pool: NoisePool | None = None

    def observation_space(self, space: spaces.Dict) -> spaces.Dict:
        depth = spaces.Box(0, self.max_depth_mm, space["depth"].shape, np.uint16)
        return spaces.Dict({"rgb": space["rgb"], "depth": depth})

    def reset(self, rng: np.random.Generator, space: spaces.Dict) -> None:
        # One exposure and white balance per episode, like the camera's auto settings.
        self._jitter = ColorJitter.draw(rng, self.config)
        self._rgb_pool = NoisePool(rng, _shape(space["rgb"]))
        self._depth_pool = NoisePool(rng, _shape(space["depth"]))

    def begin_frame(self, rng: np.random.Generator) -> dict[str, Any]:
        return {}

    def depth(self, depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return apply_depth(depth, rng, self.config, self.max_depth_mm, False, self._depth_pool)

    def rgb(self, rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        if self._jitter is None:
            raise RuntimeError("SensorModel: reset() before the first frame")
        return apply_rgb(rgb, rng, self.config, self._jitter, self._rgb_pool)


def _shape(space: spaces.Space[Any]) -> tuple[int, ...]:
    assert space.shape is not None
    return space.shape


class Sunlight:
    """Washed-out depth in bursts (``config.sunlight_share`` of the frames in the long run)
    and glare on the colour image of those frames. Works on depth in any unit (a lost
    reading is 0) and changes the arrays it is given."""

    def __init__(self, config: SensorConfig, glare_strength: float = 0.35) -> None:
        self.config = config
        self.glare_strength = glare_strength
        self._bursts = SunlightBursts(config)
        self.washed = False

    def observation_space(self, space: spaces.Dict) -> spaces.Dict:
        return space

    def reset(self, rng: np.random.Generator, space: spaces.Dict) -> None:
        self._bursts = SunlightBursts(self.config)  # every episode starts in shade
        self.washed = False

    def begin_frame(self, rng: np.random.Generator) -> dict[str, Any]:
        self.washed = self._bursts.step(rng)
        return {"sunlight": self.washed}

    def depth(self, depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        if self.washed:
            wash_out(depth, rng, region=bool(rng.random() < self.config.sunlight_region_share))
        return depth

    def rgb(self, rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return glare(rgb, rng, self.glare_strength) if self.washed else rgb


# --- episode limits ---------------------------------------------------------------------
class _Limit(gymnasium.Wrapper[Observation, Any, Observation, Any]):
    """A wrapper that truncates an episode with an outcome name and refuses steps after it."""

    outcome = ""

    def __init__(self, env: gymnasium.Env[Observation, Any]) -> None:
        super().__init__(env)
        self._over = True

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._over = False
        self._started(info)
        return obs, info

    def step(self, action: Command | np.ndarray) -> Step:
        if self._over:
            raise RuntimeError("the episode is over (or never started): call reset() first")
        obs, reward, terminated, truncated, info = self.env.step(action)
        if not (terminated or truncated) and self._reached(info):
            truncated = True
            info["outcome"] = self.outcome
        self._over = terminated or truncated
        return obs, reward, terminated, truncated, info

    def _started(self, info: dict[str, Any]) -> None:
        pass

    def _reached(self, info: dict[str, Any]) -> bool:
        raise NotImplementedError


class StallLimit(_Limit):
    """Truncates (outcome ``stalled``) once the robot has stood still for ``stall_s``
    (``info["still_s"]``); an obstacle stop, which the environment ends sooner, comes first."""

    outcome = STALLED

    def __init__(self, env: gymnasium.Env[Observation, Any], stall_s: float) -> None:
        if stall_s <= 0:
            raise ValueError(f"stall_s must be positive, got {stall_s}")
        super().__init__(env)
        self.stall_s = stall_s

    def _reached(self, info: dict[str, Any]) -> bool:
        return bool(info["still_s"] >= self.stall_s)


class TimeLimit(_Limit):
    """Truncates (outcome ``timeout``) once ``info["time_s"]`` reaches the limit: a number of
    seconds, or a function of the episode's row length (``SimConfig.timeout_s``)."""

    outcome = TIMEOUT

    def __init__(
        self,
        env: gymnasium.Env[Observation, Any],
        limit_s: float | Callable[[float], float],
    ) -> None:
        if not callable(limit_s) and limit_s <= 0:
            raise ValueError(f"limit_s must be positive, got {limit_s}")
        super().__init__(env)
        self.limit_s = limit_s
        self.episode_limit_s = 0.0

    def _started(self, info: dict[str, Any]) -> None:
        limit = self.limit_s
        self.episode_limit_s = float(limit(info["row_length_m"]) if callable(limit) else limit)

    def _reached(self, info: dict[str, Any]) -> bool:
        # Time adds up in steps of 1 / rate; the tolerance keeps 10 x 0.1 s at 1 s.
        return bool(info["time_s"] >= self.episode_limit_s - 1e-9)


# --- recording --------------------------------------------------------------------------
@dataclass
class EpisodeLog:
    """Everything recorded while one episode ran."""

    index: int
    seed: int | None
    vineyard: str
    length_m: float
    obstacle: str
    rows: list[tuple[float, ...]] = field(default_factory=list)  # see COLUMNS
    sources: list[str] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)
    outcome: str = ""
    collision: str | None = None
    min_obstacle_gap_m: float | None = None
    frames: list[np.ndarray] = field(default_factory=list)
    geometry: dict[str, Any] = field(default_factory=dict)
    #: Per step the command's block phase ('' without whole-block driving).
    phases: list[str] = field(default_factory=list)
    #: A block world: the lanes completed, in the order driven (the ground truth).
    rows_done: list[int] = field(default_factory=list)

    COLUMNS = (
        "t",
        "x",
        "y",
        "yaw",
        "lateral",
        "heading",
        "linear",
        "angular",
        "elapsed",
        "sunlight",
        "row_end_m",  # the planner's row-end estimate (NaN: none)
        "row_end_event",  # 1 on the frame the planner declared the row end
        "lane",
    )

    def column(self, name: str) -> np.ndarray:
        i = self.COLUMNS.index(name)
        return np.array([r[i] for r in self.rows], dtype=np.float64)


def overlay_frame(
    rgb: np.ndarray, depth: np.ndarray, cmd: Command, max_depth_mm: int
) -> np.ndarray:
    """Colour | depth with the window and the command, small (for the animation)."""
    from vinenav.viz.overlay import draw_overlay

    left = draw_overlay(depth, cmd, max_depth_mm, rgb=rgb)
    right = draw_overlay(depth, cmd, max_depth_mm)
    both = np.hstack([left, right])
    h, w = both.shape[:2]
    # 40 % size keeps the animation small; the depth speckle compresses badly in a GIF.
    return cv2.resize(both, (w * 2 // 5, h * 2 // 5), interpolation=cv2.INTER_AREA)


class EpisodeRecorder(gymnasium.Wrapper[Observation, Any, Observation, Any]):
    """Records each episode into :attr:`episodes`: per step the truth the command was planned
    on and the command, then the final pose (planned from by no one) and the outcome.

    Put it outermost, so it sees the limits' outcomes. ``frame_every`` > 0 keeps an overlay
    picture of every that many steps (at most ``max_frames``) for the report's animation.
    """

    def __init__(
        self,
        env: gymnasium.Env[Observation, Any],
        frame_every: int = 0,
        max_frames: int = 80,
    ) -> None:
        super().__init__(env)
        self.frame_every = frame_every
        self.max_frames = max_frames
        self.episodes: list[EpisodeLog] = []
        self._last: tuple[Observation, dict[str, Any]] | None = None
        self._steps = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        vy = self._vineyard()
        log = EpisodeLog(
            len(self.episodes),
            seed,
            vy.style.name,
            vy.length_m,
            ",".join(o.kind for o in vy.obstacles),
            geometry=_geometry(vy),
        )
        self.episodes.append(log)
        self._last, self._steps = (obs, info), 0
        return obs, info

    def step(self, action: Command | np.ndarray) -> Step:
        if self._last is None:
            raise RuntimeError("the episode is over (or never started): call reset() first")
        cmd = as_command(action)
        log = self.episodes[-1]
        obs, info = self._last
        every = self.frame_every
        if every and self._steps % every == 0 and len(log.frames) < self.max_frames:
            max_mm = self.env.unwrapped.config.camera.max_depth_mm  # type: ignore[attr-defined]
            log.frames.append(overlay_frame(obs["rgb"], obs["depth"], cmd, max_mm))
        log.rows.append(_row(info, cmd, info.get("sunlight")))
        log.sources.append(cmd.source.value)
        log.reasons.append(cmd.reason)
        log.phases.append(cmd.block.phase.value if cmd.block is not None else "")
        result = self.env.step(action)
        obs, _reward, terminated, truncated, info = result
        self._steps += 1
        self._last = (obs, info)
        if terminated or truncated:
            log.rows.append(_row(info, None, False))  # the final pose closes the trajectory
            log.outcome = info["outcome"]
            log.collision = info["collision"]
            log.rows_done = list(info.get("rows_done", []))
            log.min_obstacle_gap_m = self.env.unwrapped.min_obstacle_gap_m  # type: ignore[attr-defined]
            self._last = None
        return result

    def _vineyard(self) -> Vineyard:
        vy = getattr(self.env.unwrapped, "vineyard", None)
        if not isinstance(vy, Vineyard):
            raise TypeError("EpisodeRecorder needs a VineyardEnv inside")
        return vy


def _row(info: dict[str, Any], cmd: Command | None, sunlight: Any) -> tuple[float, ...]:
    x, y, yaw = info["pose"]
    row_end = None if cmd is None else cmd.row_end
    return (
        info["time_s"],
        x,
        y,
        yaw,
        info["lateral_offset_m"],
        info["heading_error_rad"],
        0.0 if cmd is None else cmd.linear_m_s,
        0.0 if cmd is None else cmd.angular_rad_s,
        0.0 if cmd is None else cmd.elapsed_s,
        1.0 if sunlight else 0.0,
        np.nan if row_end is None or row_end.distance_m is None else row_end.distance_m,
        1.0 if row_end is not None and row_end.event else 0.0,
        float(info.get("lane", 0)),
    )


def _geometry(vy: Vineyard) -> dict[str, Any]:
    xs = np.linspace(0.0, vy.length_m, 200)
    return {
        "circles": vy.circles.copy(),
        "kinds": vy.circle_kind.copy(),
        "centerline": np.stack([xs, np.asarray(vy.centerline_y(xs))], axis=1),
        "obstacles": [(o.kind, o.x, o.y, o.size) for o in vy.obstacles],
        "spacing_m": vy.spacing_m,
        "lanes": vy.lanes,
        "side": vy.side,
        "headland_m": vy.headland_m,
    }


# --- the default composition ------------------------------------------------------------
def make_env(
    config: SimConfig | None = None, render_mode: str | None = None
) -> gymnasium.Env[Observation, Any]:
    """The simulator as every vinenav command drives it: the environment with the D435i's
    sensor model and sunlight, a stall limit and the episode timeout. Registered with
    Gymnasium as ``vinenav/VineyardRow-v0`` (:mod:`vinenav.sim`)."""
    cfg = config or SimConfig()
    sensors = (SensorModel(cfg.sensor, cfg.camera.max_depth_mm), Sunlight(cfg.sensor))
    env: gymnasium.Env[Observation, Any] = VineyardEnv(cfg, sensors, render_mode=render_mode)
    env = StallLimit(env, cfg.stall_s)
    return TimeLimit(env, cfg.timeout_s)


def make_block_env(
    config: SimConfig | None = None,
    render_mode: str | None = None,
    rows: int | None = None,
    skip: int | None = None,
    first: str | None = None,
    headland_m: float | None = None,
) -> gymnasium.Env[Observation, Any]:
    """:func:`make_env` in a block world (``config.block``, 6 rows by default; the keyword
    arguments override its fields, checked like a config file's): the observation gains
    ``odom`` (the wheel odometry's x, y, yaw) and an episode ends when the last row is done.
    Registered as ``vinenav/VineyardBlock-v0``."""
    from vinenav.config import replace_paths

    cfg = config or SimConfig()
    given = {"rows": rows, "skip": skip, "first": first, "headland_m": headland_m}
    changes = {f"block.{k}": v for k, v in given.items() if v is not None}
    if cfg.block.rows == 0 and rows is None:
        changes["block.rows"] = 6
    cfg = replace_paths(cfg, changes)
    if cfg.block.rows < 1:
        raise ValueError(f"a block env needs at least 1 row, got {cfg.block.rows}")
    return make_env(cfg, render_mode)
