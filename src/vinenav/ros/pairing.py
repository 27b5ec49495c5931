"""Pairs depth and colour frames by header stamp (an approximate-time synchroniser).

Each stream must move forward in time: a frame whose stamp is not after the previous
one of its stream is a fault (a camera driver restarting, a bag looped, clocks reset).
After such a fault the stream restarts from the new stamp.
A frame pairs with the other stream's buffered frame nearest in stamp, within ``slop_s``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Literal

import numpy as np

from vinenav.errors import PairingError

Stream = Literal["depth", "colour"]


@dataclass(frozen=True)
class Frame:
    stream: Stream
    stamp_s: float
    image: np.ndarray


@dataclass(frozen=True)
class Pair:
    depth: Frame
    colour: Frame

    @property
    def stamp_s(self) -> float:
        # The depth frame drives the control law, so its time is the command's.
        return self.depth.stamp_s


class FramePairer:
    """Keeps the last few frames of each stream and returns a pair when one matches."""

    def __init__(self, slop_s: float, buffer: int = 5) -> None:
        if slop_s <= 0:
            raise ValueError(f"slop_s must be positive, got {slop_s}")
        self.slop_s = slop_s
        self._frames: dict[Stream, deque[Frame]] = {
            "depth": deque(maxlen=buffer),
            "colour": deque(maxlen=buffer),
        }
        self._last: dict[Stream, float | None] = {"depth": None, "colour": None}

    def last_stamp(self, stream: Stream) -> float | None:
        return self._last[stream]

    def push(self, frame: Frame) -> Pair | None:
        """Add a frame; the pair it completes, or None. Raises PairingError if out of order."""
        last = self._last[frame.stream]
        if last is not None and frame.stamp_s <= last:
            # Restart from the new time base, so a driver restart or a looped bag costs one
            # refused frame per stream instead of refusing everything that follows.
            self._last[frame.stream] = frame.stamp_s
            for q in self._frames.values():
                q.clear()
            raise PairingError(
                f"{frame.stream} frame out of order: stamp {frame.stamp_s:.6f} s is not after "
                f"the previous {last:.6f} s"
            )
        self._last[frame.stream] = frame.stamp_s
        other_stream: Stream = "colour" if frame.stream == "depth" else "depth"
        others = self._frames[other_stream]
        best = min(others, key=lambda f: abs(f.stamp_s - frame.stamp_s), default=None)
        if best is None or abs(best.stamp_s - frame.stamp_s) > self.slop_s:
            self._frames[frame.stream].append(frame)
            return None
        # Everything up to the matched frame is consumed: older frames can no longer pair.
        while others and others[0].stamp_s <= best.stamp_s:
            others.popleft()
        mine = self._frames[frame.stream]
        while mine and mine[0].stamp_s <= frame.stamp_s:
            mine.popleft()
        if frame.stream == "depth":
            return Pair(depth=frame, colour=best)
        return Pair(depth=best, colour=frame)

    def reset(self) -> None:
        """Forget buffered frames and stamps (after a fault, so the streams can restart)."""
        for q in self._frames.values():
            q.clear()
        self._last = {"depth": None, "colour": None}
