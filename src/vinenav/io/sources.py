"""A common frame source: depth + colour pairs, from a bag, a RealSense or the simulator.

A source yields :class:`Frame` objects. A frame that could not be decoded still comes
out, with ``error`` set, so the caller stops the robot with that reason instead of
silently skipping time. Closed-loop sources (the simulator) take the planner's command
back through :meth:`FrameSource.feedback`.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from vinenav.core.types import Command


@dataclass(frozen=True)
class Frame:
    """One paired RGB-D frame (or the reason there is none at ``stamp_s``)."""

    stamp_s: float
    depth: np.ndarray | None  # HxW uint16 millimetres
    rgb: np.ndarray | None  # HxWx3 uint8, RGB order
    error: str = ""
    info: dict[str, object] = field(default_factory=dict)  # ground truth (simulator), if any

    @property
    def ok(self) -> bool:
        return not self.error and self.depth is not None and self.rgb is not None


class FrameSource(Protocol):
    """Anything that yields frames; ``feedback`` lets closed-loop sources act on commands."""

    def __iter__(self) -> Iterator[Frame]: ...

    def feedback(self, command: Command) -> None: ...

    def close(self) -> None: ...


@dataclass
class PairStats:
    pairs: int = 0
    unpaired_depth: int = 0
    unpaired_color: int = 0
    out_of_order: int = 0


class TimestampPairer:
    """Pairs two time-ordered streams (depth, colour) by nearest stamp within a tolerance.

    Streaming, so a long bag never sits in memory: a frame is dropped only once the other
    stream has moved past it by more than the tolerance. A frame older than the newest one
    already seen on its stream is out of order and dropped (counted in ``stats``).
    """

    def __init__(self, tolerance_s: float = 0.02) -> None:
        if tolerance_s < 0:
            raise ValueError(f"pairing tolerance {tolerance_s} s must be >= 0")
        self.tolerance_s = tolerance_s
        self._depth: deque[tuple[float, object]] = deque()
        self._color: deque[tuple[float, object]] = deque()
        self._last = {"depth": -np.inf, "color": -np.inf}
        self.stats = PairStats()

    def push(self, kind: str, stamp_s: float, item: object) -> list[tuple[float, object, object]]:
        """Add a depth or colour item; return the ``(depth_stamp, depth, colour)`` pairs made."""
        if kind not in self._last:
            raise ValueError(f"stream kind {kind!r} is not 'depth' or 'color'")
        if stamp_s < self._last[kind]:
            self.stats.out_of_order += 1
            return []
        self._last[kind] = stamp_s
        (self._depth if kind == "depth" else self._color).append((stamp_s, item))
        return self._match()

    def last_stamp(self, kind: str) -> float:
        """The newest stamp accepted on a stream (-inf before the first)."""
        return float(self._last[kind])

    def _match(self) -> list[tuple[float, object, object]]:
        out: list[tuple[float, object, object]] = []
        while self._depth and self._color:
            (td, d), (tc, c) = self._depth[0], self._color[0]
            if abs(td - tc) <= self.tolerance_s:
                # A later colour frame could be nearer: wait for it unless it cannot be.
                if len(self._color) > 1 and abs(self._color[1][0] - td) < abs(tc - td):
                    self._color.popleft()
                    self.stats.unpaired_color += 1
                    continue
                if len(self._depth) > 1 and abs(self._depth[1][0] - tc) < abs(td - tc):
                    self._depth.popleft()
                    self.stats.unpaired_depth += 1
                    continue
                self._depth.popleft()
                self._color.popleft()
                self.stats.pairs += 1
                out.append((td, d, c))
            elif tc < td:
                self._color.popleft()
                self.stats.unpaired_color += 1
            else:
                self._depth.popleft()
                self.stats.unpaired_depth += 1
        return out

    def flush(self) -> None:
        """End of stream: whatever is left has no partner."""
        self.stats.unpaired_depth += len(self._depth)
        self.stats.unpaired_color += len(self._color)
        self._depth.clear()
        self._color.clear()


class SourceError(ValueError):
    """A frame source that cannot be opened as asked."""


#: The kinds :func:`open_source` opens.
SOURCE_KINDS = ("realsense", "bag", "sim")


def open_source(
    spec: Sequence[str],
    *,
    width: int = 640,
    height: int = 480,
    fps: int = 30,
    sim: Mapping[str, Any] | None = None,
    seed: int = 0,
) -> Any:
    """The frame source ``spec`` names: ``["realsense"]``, ``["bag", FILE]`` or ``["sim"]``.

    ``width``/``height``/``fps``: the RealSense streams; ``sim``: ``sim:`` settings for the
    simulator (validated like a config file's), ``seed`` its episode seed.
    """
    if not spec:
        raise SourceError(f"no source given (one of {', '.join(SOURCE_KINDS)})")
    kind, rest = spec[0], list(spec[1:])
    if kind not in SOURCE_KINDS:
        raise SourceError(f"--source {kind!r} is not one of {', '.join(SOURCE_KINDS)}")
    if kind == "bag":
        if len(rest) != 1:
            raise SourceError(
                "--source bag needs exactly one FILE (a RealSense recording or a bag)"
            )
        return open_recording(Path(rest[0]))
    if rest:
        raise SourceError(f"--source {kind} takes no file (got {' '.join(rest)})")
    if kind == "realsense":
        from vinenav.io.realsense import RealSenseError, RealSenseLive

        try:
            return RealSenseLive(width, height, fps)
        except RealSenseError as exc:
            raise SourceError(str(exc)) from exc
    from vinenav.config import from_mapping
    from vinenav.sim.config import SimConfig
    from vinenav.sim.source import SimSource
    from vinenav.sim.wrappers import make_env

    config = from_mapping(SimConfig, dict(sim or {}), prefix="sim")
    return SimSource(make_env(config), seed=seed)


def open_recording(path: Path) -> Any:
    """A RealSense recording through the SDK when it is one, otherwise any bag via rosbags."""
    from vinenav.io.bags import BagFrames

    frames = BagFrames(path)  # BagError (a ValueError) names the file and the problem
    if frames.info.realsense and path.is_file() and path.suffix == ".db3":
        try:
            from vinenav.io.realsense import RealSenseError, RealSensePlayback

            return RealSensePlayback(path)
        except (ImportError, RealSenseError):
            pass  # no SDK, or one that cannot play it: rosbags reads it too
    return frames
