"""The simulator as a frame source: each command the planner gives drives the next frame."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import gymnasium
import numpy as np

from vinenav.core.types import Command
from vinenav.io.sources import Frame


class SimSource:
    """Frames of one episode of a simulator environment (:func:`vinenav.sim.wrappers.make_env`),
    closed loop, for :func:`vinenav.io.drive.drive`.

    ``feedback(command)`` must be called once after each frame: it steps the environment, so
    the last command given is always carried out. The episode's ground truth travels in
    ``Frame.info``; iteration ends when the episode does, with its :attr:`outcome`.
    ``reset(seed=None)`` continues the environment's generator (the next episode of a run).
    ``on_reset(info)`` (optional) is called after the environment's reset, before the first
    frame; the odometry (``info["odom"]``) travels in ``Frame.odom``.
    """

    def __init__(
        self,
        env: gymnasium.Env[dict[str, np.ndarray], Any],
        seed: int | None = None,
        options: dict[str, Any] | None = None,
        on_reset: Callable[[dict[str, Any]], None] | None = None,
    ) -> None:
        self.env = env
        self.on_reset = on_reset
        self.seed = seed
        self.options = options
        self.outcome = ""
        self._next: tuple[dict[str, np.ndarray], dict[str, Any]] | None = None
        self._ended = False

    def __iter__(self) -> Iterator[Frame]:
        obs, info = self.env.reset(seed=self.seed, options=self.options)
        self.outcome, self._ended = "", False
        if self.on_reset is not None:
            self.on_reset(info)
        while not self._ended:
            self._next = None
            odom = info.get("odom")
            yield Frame(
                float(info["time_s"]),
                obs["depth"],
                obs["rgb"],
                info=info,
                odom=None if odom is None else (float(odom[0]), float(odom[1]), float(odom[2])),
            )
            if self._next is None:
                raise RuntimeError("SimSource: call feedback(command) after each frame")
            obs, info = self._next

    def feedback(self, command: Command) -> None:
        if self._next is not None or self._ended:
            raise RuntimeError("SimSource: one feedback(command) per frame")
        obs, _reward, terminated, truncated, info = self.env.step(command)
        self._next = (obs, info)
        if terminated or truncated:
            self.outcome = str(info.get("outcome", ""))
            self._ended = True

    def close(self) -> None:
        self.env.close()
