"""Frame watchdog: says why the robot must stop when the newest frames are too old.

Times are the node's monotonic clock at arrival, not header stamps, so a camera
whose clock differs from the robot's cannot hide a stalled stream.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Watchdog:
    timeout_s: float
    started_s: float
    depth_s: float | None = None
    color_s: float | None = None
    pair_s: float | None = None
    expired: bool = field(default=False, init=False)

    def __post_init__(self) -> None:
        if self.timeout_s <= 0:
            raise ValueError(f"timeout_s must be positive, got {self.timeout_s}")

    def feed(self, stream: str, now_s: float) -> None:
        """A frame of ``stream`` ("depth" or "color") arrived."""
        if stream == "depth":
            self.depth_s = now_s
        elif stream == "color":
            self.color_s = now_s
        else:
            raise ValueError(f"unknown stream {stream!r} (depth or color)")

    def paired(self, now_s: float) -> None:
        """A depth/colour pair reached the planner."""
        self.pair_s = now_s

    def check(self, now_s: float) -> str | None:
        """None while fresh; else the reason to stop. Updates :attr:`expired`."""
        reason = self._reason(now_s)
        self.expired = reason is not None
        return reason

    def _reason(self, now_s: float) -> str | None:
        t = self.timeout_s
        for name, seen in (("depth", self.depth_s), ("color", self.color_s)):
            if seen is None:
                waited = now_s - self.started_s
                if waited > t:
                    return (
                        f"watchdog: no {name} frame received in {waited:.2f} s (timeout {t:.2f} s)"
                    )
                return None  # still starting up; nothing has moved the robot yet
            age = now_s - seen
            if age > t:
                return f"watchdog: newest {name} frame is {age:.2f} s old (timeout {t:.2f} s)"
        since = now_s - (self.pair_s if self.pair_s is not None else self.started_s)
        if since > t:
            return (
                f"watchdog: no depth/color pair for {since:.2f} s (timeout {t:.2f} s); "
                "are their stamps within ros.pair_slop_s?"
            )
        return None
