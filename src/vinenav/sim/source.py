"""The simulator as a frame source: each command the planner gives drives the next frame."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from vinenav.core.types import Command
from vinenav.io.sources import Frame


class SimSource:
    """Frames of one :class:`vinenav.sim.env.VineyardEnv` episode, closed loop.

    ``feedback(command)`` must be called after each frame; the episode's ground truth
    travels in ``Frame.info``. Iteration ends when the episode does.
    """

    def __init__(
        self, config: Any = None, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> None:
        from vinenav.sim.env import VineyardEnv

        self.env = VineyardEnv(config)
        self.seed = seed
        self.options = options
        self._command: Command | None = None
        self.outcome = ""

    def __iter__(self) -> Iterator[Frame]:
        obs, info = self.env.reset(seed=self.seed, options=self.options)
        while True:
            self._command = None
            yield Frame(float(info["time_s"]), obs["depth"], obs["rgb"], info=info)
            if self._command is None:
                raise RuntimeError("SimSource: call feedback(command) after each frame")
            obs, _reward, terminated, truncated, info = self.env.step(self._command)
            if terminated or truncated:
                self.outcome = str(info.get("outcome", ""))
                return

    def feedback(self, command: Command) -> None:
        self._command = command

    def close(self) -> None:
        self.env.close()
