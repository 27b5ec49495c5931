"""The MuJoCo vineyard simulator: procedural vineyards, a simulated D435i, a Jackal-like
robot, a Gymnasium-style environment and the closed-loop evaluation behind ``vinenav sim``."""

from vinenav.sim import gl  # noqa: F401  (MUJOCO_GL must be set before mujoco is imported)
