"""The per-camera sampling tables of the lane and row-end measures, kept for the last call.

Both measures precompute tables per frame size, intrinsics, config and mount. The planner
passes the same objects frame after frame, so the last call's tables are found by identity:
hashing four dataclasses per frame costs more than a tenth of either measure.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

from vinenav.core.camera import CameraMount, Intrinsics

__all__ = ["LastSampling"]

C = TypeVar("C")
V = TypeVar("V")


class LastSampling(Generic[C, V]):
    """``make(shape, intr, cfg, mount)``, remembered for the last arguments (matched by
    identity, the shape by value); any other arguments call ``make`` again."""

    def __init__(self, make: Callable[[tuple[int, int], Intrinsics, C, CameraMount], V]) -> None:
        self._make = make
        self._entry: tuple[tuple[int, int], Intrinsics, C, CameraMount, V] | None = None

    def get(self, shape: tuple[int, int], intr: Intrinsics, cfg: C, mount: CameraMount) -> V:
        last = self._entry
        if (
            last is not None
            and last[0] == shape
            and last[1] is intr
            and last[2] is cfg
            and last[3] is mount
        ):
            return last[4]
        value = self._make(shape, intr, cfg, mount)
        self._entry = (shape, intr, cfg, mount, value)  # one assignment: safe across threads
        return value
