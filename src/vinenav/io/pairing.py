"""Pairs depth and colour frames by stamp: the one pairer of the ROS nodes, bags and RealSense.

Frames are pushed in arrival order. A frame pairs at once with the other stream's buffered
frame nearest in stamp, within ``slop_s`` (an approximate-time synchroniser that never
waits for a later, perhaps nearer, frame: on the robot that wait would be a frame of
latency). Replaying a recording in its recorded order therefore pairs exactly as the node
did live.

Each stream must move forward in time. A frame whose stamp is not after the previous one of
its stream (a driver restart, a looped bag, a reset clock, a duplicate) is out of order, and
``on_out_of_order`` says what happens to it; it is counted in :attr:`Pairer.stats` either way:

- ``"fault"``: the push returns a :class:`~vinenav.io.sources.Frame` with ``error`` set
  (the caller stops the robot with that reason), the buffers are emptied and the stream
  restarts from the new stamp, so a restart costs one refused frame per stream instead of
  refusing everything that follows;
- ``"drop"``: the frame is discarded and nothing else changes.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from vinenav.io.sources import Frame

Stream = Literal["depth", "color"]
OutOfOrder = Literal["drop", "fault"]
STREAMS: tuple[Stream, ...] = get_args(Stream)
POLICIES: tuple[OutOfOrder, ...] = get_args(OutOfOrder)


@dataclass
class PairStats:
    """What became of the frames pushed so far."""

    pairs: int = 0
    unpaired_depth: int = 0
    unpaired_color: int = 0
    out_of_order: int = 0


@dataclass(frozen=True)
class _Item:
    stamp_s: float
    image: np.ndarray


class Pairer:
    """Keeps the last ``buffer`` frames of each stream; :meth:`push` returns the pairs."""

    def __init__(self, slop_s: float, on_out_of_order: OutOfOrder, buffer: int = 5) -> None:
        if not slop_s >= 0:
            raise ValueError(f"pairing slop {slop_s} s must be >= 0")
        if on_out_of_order not in POLICIES:
            raise ValueError(
                f"on_out_of_order {on_out_of_order!r} is not one of {', '.join(POLICIES)}"
            )
        if buffer < 1:
            raise ValueError(f"pairing buffer {buffer} must be >= 1")
        self.slop_s = slop_s
        self.on_out_of_order = on_out_of_order
        self._buffer = buffer
        self._frames: dict[Stream, deque[_Item]] = {s: deque() for s in STREAMS}
        self._last: dict[Stream, float] = {s: -np.inf for s in STREAMS}
        self.stats = PairStats()

    def push(self, stream: Stream, stamp_s: float, image: np.ndarray) -> Frame | None:
        """Add a frame. The pair it completes (stamped with the depth frame's time: the depth
        frame drives the control law); with ``"fault"``, a frame out of order as a Frame with
        ``error`` set; else None (waiting for a partner, or dropped)."""
        if stream not in STREAMS:
            raise ValueError(f"stream {stream!r} is not 'depth' or 'color'")
        last = self._last[stream]
        if not stamp_s > last:
            self.stats.out_of_order += 1
            if self.on_out_of_order == "drop":
                return None
            self._last[stream] = stamp_s
            self._discard_all()
            return Frame(
                stamp_s,
                None,
                None,
                error=f"{stream} frame out of order: stamp {stamp_s:.6f} s is not after "
                f"the previous {last:.6f} s",
            )
        self._last[stream] = stamp_s
        other: Stream = "color" if stream == "depth" else "depth"
        others, mine = self._frames[other], self._frames[stream]
        best = min(others, key=lambda f: abs(f.stamp_s - stamp_s), default=None)
        if best is None or abs(best.stamp_s - stamp_s) > self.slop_s:
            if len(mine) == self._buffer:
                mine.popleft()
                self._unpaired(stream, 1)
            mine.append(_Item(stamp_s, image))
            return None
        # Everything up to the matched frame is consumed: older frames can no longer pair.
        while others[0] is not best:
            others.popleft()
            self._unpaired(other, 1)
        others.popleft()
        self._unpaired(stream, len(mine))  # all older than this frame
        mine.clear()
        self.stats.pairs += 1
        if stream == "depth":
            return Frame(stamp_s, image, best.image)
        return Frame(best.stamp_s, best.image, image)

    def flush(self) -> None:
        """End of the streams: whatever is buffered has no partner."""
        self._discard_all()

    def _discard_all(self) -> None:
        for s, q in self._frames.items():
            self._unpaired(s, len(q))
            q.clear()

    def _unpaired(self, stream: Stream, n: int) -> None:
        if stream == "depth":
            self.stats.unpaired_depth += n
        else:
            self.stats.unpaired_color += n
