"""The MuJoCo vineyard simulator: procedural vineyards, a simulated D435i, a Jackal-like
robot, a Gymnasium environment and the closed-loop evaluation behind ``vinenav sim``.
MuJoCo itself loads only when a name that needs it is used.

Importing this package registers the default simulator (:func:`vinenav.sim.wrappers.make_env`)
with Gymnasium: ``gymnasium.make("vinenav/VineyardRow-v0", config=..., render_mode=...)``, or
without importing it first, ``gymnasium.make("vinenav.sim:vinenav/VineyardRow-v0")``; the
block world as ``vinenav/VineyardBlock-v0`` (``rows=``, ``skip=``, ``first=``,
``headland_m=``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vinenav._lazy import attach
from vinenav.sim import gl  # noqa: F401  (MUJOCO_GL must be set before mujoco is imported)

if TYPE_CHECKING:
    from vinenav.sim.camera import RgbdCamera
    from vinenav.sim.config import RobotConfig, SimConfig
    from vinenav.sim.env import VineyardEnv
    from vinenav.sim.evaluate import EpisodeLog, run_episode, summarize
    from vinenav.sim.source import SimSource
    from vinenav.sim.synth import generate_dataset
    from vinenav.sim.vineyard import Vineyard, VineyardStyle, generate

__all__ = [
    "EpisodeLog",
    "RgbdCamera",
    "RobotConfig",
    "SimConfig",
    "SimSource",
    "Vineyard",
    "VineyardEnv",
    "VineyardStyle",
    "generate",
    "generate_dataset",
    "run_episode",
    "summarize",
]

#: The Gymnasium id of the default simulator.
ENV_ID = "vinenav/VineyardRow-v0"
#: The Gymnasium id of the block world (:func:`vinenav.sim.wrappers.make_block_env`).
BLOCK_ENV_ID = "vinenav/VineyardBlock-v0"


def _register() -> None:
    try:  # gymnasium comes with the sim extra; without it there is nothing to register
        from gymnasium.envs.registration import register, registry
    except ImportError:
        return
    if ENV_ID not in registry:
        # No max_episode_steps: make_env has its own time limit (SimConfig.timeout_s).
        register(id=ENV_ID, entry_point="vinenav.sim.wrappers:make_env")
    if BLOCK_ENV_ID not in registry:
        register(id=BLOCK_ENV_ID, entry_point="vinenav.sim.wrappers:make_block_env")


_register()

__getattr__, __dir__ = attach(
    __name__,
    {
        "VineyardEnv": "vinenav.sim.env",
        "RobotConfig": "vinenav.sim.config",
        "SimConfig": "vinenav.sim.config",
        "Vineyard": "vinenav.sim.vineyard",
        "VineyardStyle": "vinenav.sim.vineyard",
        "generate": "vinenav.sim.vineyard",
        "EpisodeLog": "vinenav.sim.evaluate",
        "run_episode": "vinenav.sim.evaluate",
        "summarize": "vinenav.sim.evaluate",
        "SimSource": "vinenav.sim.source",
        "RgbdCamera": "vinenav.sim.camera",
        "generate_dataset": "vinenav.sim.synth",
    },
)
