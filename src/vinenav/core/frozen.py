"""Frozen-camera detection: a camera that keeps sending the same picture must stop the robot.

A driver or bridge that hangs can go on publishing its last image with fresh stamps (or one
message with one stamp, again and again); the planner would then drive on an old view of the
world. A live sensor never repeats itself: depth noise and RGB pixel noise change every frame.
So the planner stops, with the reason, when for longer than ``planner.max_frozen_s``

- the frame pair is the same while the stamps advance (measured in stamp time), or
- the stamp is the same (measured on the monotonic clock: stamp time does not move then).

"The same" is a sampled comparison: 16 whole rows, evenly spaced, of the depth frame (and of
the RGB frame when given) equal the previous frame's (integer rows compared as bytes). For a
frozen stream that is exact (the frames are identical, so every sample is); a live one
differs in thousands of pixels, so the samples see it at once. Whole rows are a memory copy
each: a few microseconds a 640 x 480 pair.
The RGB frame takes part because a depth frame can legitimately repeat: a covered lens or
full sunlight gives all-zero depth, frame after frame, while the colour image still moves
(and the CNN backup drives on it).
A new frame size, a stamp going back, or :meth:`FrozenCamera.reset` start the check afresh.
``max_frozen_s`` = 0 switches it off.
"""

from __future__ import annotations

import math

import numpy as np

#: Samples: at most this many whole rows of each frame are compared.
SAMPLE_ROWS = 16


class FrozenCamera:
    """Remembers the previous frame pair's samples and stamp; :meth:`check` says if frozen."""

    def __init__(self, max_frozen_s: float) -> None:
        self.max_frozen_s = max_frozen_s
        self.reset()

    def reset(self) -> None:
        self._samples: tuple[_Sample, _Sample | None] | None = None
        self._same_since_s = 0.0  # stamp of the first frame of the current picture
        self._stamp: float | None = None
        self._stamp_since_wall_s = 0.0  # monotonic time the current stamp was first seen

    def check(
        self, depth: np.ndarray, rgb: np.ndarray | None, stamp_s: float, wall_s: float
    ) -> str | None:
        """The reason to stop if the camera is frozen at this frame pair, else None."""
        if not self.max_frozen_s > 0:
            return None
        samples = (_sample(depth), None if rgb is None else _sample(rgb))
        # Integer samples are (shape, dtype, bytes): one tuple comparison, a memcmp that
        # stops at the first difference (a live frame differs in its first row).
        same = self._samples is not None and _equal(samples, self._samples)
        self._samples = samples
        if not same or stamp_s < self._same_since_s:
            self._same_since_s = stamp_s
        if stamp_s != self._stamp:
            self._stamp, self._stamp_since_wall_s = stamp_s, wall_s
        picture_s = stamp_s - self._same_since_s
        stuck_s = wall_s - self._stamp_since_wall_s
        if picture_s > self.max_frozen_s:
            return (
                f"frozen camera: the same frame for {picture_s:.2f} s "
                f"(planner.max_frozen_s {self.max_frozen_s:g})"
            )
        if stuck_s > self.max_frozen_s:
            return (
                f"frozen camera: the stamp stuck at {_stamp_text(stamp_s)} s for {stuck_s:.2f} s "
                f"(planner.max_frozen_s {self.max_frozen_s:g})"
            )
        return None


#: One frame's sample: (shape, dtype, bytes) of integer rows (the planner's uint16 depth and
#: uint8 colour), a copy of other rows (float rows compare by value: NaN never equals).
_Sample = tuple[tuple[int, ...], str, bytes] | np.ndarray


def _sample(image: np.ndarray) -> _Sample:
    step = max(1, math.ceil(image.shape[0] / SAMPLE_ROWS))
    rows = image[step // 2 :: step]
    if rows.dtype.kind in "biu":
        return rows.shape, rows.dtype.str, rows.tobytes()
    return rows.copy()


def _equal(a: tuple[_Sample, _Sample | None], b: tuple[_Sample, _Sample | None]) -> bool:
    for x, y in zip(a, b, strict=True):
        if x is None or y is None:
            if x is not y:
                return False
        elif isinstance(x, tuple) or isinstance(y, tuple):
            if not (isinstance(x, tuple) and isinstance(y, tuple) and x == y):
                return False
        elif x.shape != y.shape or not np.array_equal(x, y):
            return False
    return True


def _stamp_text(stamp_s: float) -> str:
    return f"{stamp_s:.3f}" if abs(stamp_s) < 1e12 else f"{stamp_s:.6g}"
