"""The one timing helper of the benchmarks: per-call wall (and thread CPU) times and their
summary, median / p99 / mean in milliseconds and frames per second.

numpy only, so that the middleware benchmark can use it from the ROS 1 interpreter too.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Timing:
    """Per-call durations in milliseconds (``cpu_ms`` empty when CPU time was not taken)."""

    wall_ms: np.ndarray
    cpu_ms: np.ndarray

    @classmethod
    def of_seconds(cls, seconds: Iterable[float]) -> Timing:
        """Durations measured elsewhere (e.g. message latencies), in seconds."""
        return cls(np.asarray(list(seconds), dtype=np.float64) * 1e3, np.empty(0))

    @property
    def repeats(self) -> int:
        return int(self.wall_ms.size)

    @property
    def median_ms(self) -> float:
        return float(np.median(self.wall_ms))

    @property
    def mean_ms(self) -> float:
        return float(self.wall_ms.mean())

    @property
    def max_ms(self) -> float:
        return float(self.wall_ms.max())

    def percentile_ms(self, q: float) -> float:
        return float(np.percentile(self.wall_ms, q))

    @property
    def p99_ms(self) -> float:
        return self.percentile_ms(99)

    @property
    def cpu_median_ms(self) -> float:
        return float(np.median(self.cpu_ms))

    @property
    def fps(self) -> float:
        """Frames per second of a typical call (from the median)."""
        return 1e3 / self.median_ms

    @property
    def mean_fps(self) -> float:
        """Throughput: calls per second over the whole run (from the mean)."""
        return 1e3 / self.mean_ms

    def as_dict(self) -> dict[str, float]:
        """The record of :func:`time_ms` (the fields the bench JSON has always had)."""
        return {
            "median_ms": self.median_ms,
            "p99_ms": self.p99_ms,
            "mean_ms": self.mean_ms,
            "cpu_median_ms": self.cpu_median_ms,
            "repeats": self.repeats,
        }


def measure(fn: Callable[[], object], repeats: int, warmup: int = 5) -> Timing:
    """Call ``fn()`` ``warmup`` times untimed, then ``repeats`` times timed.

    Thread CPU time is taken beside the wall time: with one thread everything runs on the
    calling thread, so its CPU time is the work itself, without the time other processes on a
    shared machine held the core.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    for _ in range(warmup):
        fn()
    wall = np.empty(repeats)
    cpu = np.empty(repeats)
    for i in range(repeats):
        c0 = time.thread_time()
        t0 = time.perf_counter()
        fn()
        wall[i] = time.perf_counter() - t0
        cpu[i] = time.thread_time() - c0
    return Timing(wall * 1e3, cpu * 1e3)


def time_ms(fn: Callable[[], object], repeats: int, warmup: int = 5) -> dict[str, float]:
    """Median, p99 and mean wall time of ``fn()`` in milliseconds, median thread CPU time."""
    return measure(fn, repeats, warmup).as_dict()
