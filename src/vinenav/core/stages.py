"""Per-stage wall times of :meth:`vinenav.core.planner.Planner.plan`, for the benchmarks.

A planner with a :class:`StageClock` in ``stage_clock`` marks the end of each stage of a
frame; the clock adds the time since the previous mark to that stage (a stage marked twice in
one frame, as shaping and telemetry around the row-end tracker, gets both shares). Without a
clock (the default) the planner only tests ``stage_clock is None`` at each mark.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

#: The stages in the order the planner runs them; ``backup`` is the CNN / cue fallback.
STAGES: tuple[str, ...] = (
    "frames",
    "mount",
    "obstacle",
    "detector",
    "law_lane",
    "backup",
    "row_end",
    "shaping_telemetry",
)


class StageClock:
    """Per frame and stage, the wall seconds spent (0 for a stage the frame skipped)."""

    def __init__(self, now: Callable[[], float] = time.perf_counter) -> None:
        #: The time source (seconds; the planner's own start stamp is perf_counter's).
        self.now = now
        self.frames: list[dict[str, float]] = []
        self._current: dict[str, float] = {}
        self._last = 0.0

    def start(self, now: float | None = None) -> None:
        """A frame begins (``now``: its ``time.perf_counter()``, if the caller took it)."""
        self._current = {}
        self._last = self.now() if now is None else now

    def mark(self, stage: str) -> None:
        """``stage`` ends now: it gets the time since the previous mark."""
        if stage not in STAGES:
            raise ValueError(f"unknown stage {stage!r} (expected one of {', '.join(STAGES)})")
        now = self.now()
        self._current[stage] = self._current.get(stage, 0.0) + now - self._last
        self._last = now

    def stop(self) -> None:
        """The frame is done: keep its stage times."""
        self.frames.append({s: self._current.get(s, 0.0) for s in STAGES})
        self._current = {}

    def median_ms(self) -> dict[str, float]:
        """Each stage's median over the frames so far, in milliseconds."""
        if not self.frames:
            raise ValueError("no frames timed")
        return {s: float(np.median([f[s] for f in self.frames])) * 1e3 for s in STAGES}
