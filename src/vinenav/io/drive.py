"""The loop every offline or live run shares: frames in, one fail-safe command per frame out."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from vinenav.core.planner import Planner
from vinenav.core.types import Command
from vinenav.io.sources import Frame, FrameSource


@dataclass
class DriveStats:
    frames: int = 0
    stops: int = 0
    sources: Counter[str] = field(default_factory=Counter)
    stop_reasons: Counter[str] = field(default_factory=Counter)
    elapsed_s: float = 0.0

    def as_dict(self) -> dict[str, object]:
        return {
            "frames": self.frames,
            "stops": self.stops,
            "sources": dict(self.sources),
            "stop_reasons": dict(self.stop_reasons.most_common(10)),
            "planner_ms_mean": 1000.0 * self.elapsed_s / self.frames if self.frames else None,
        }


def command_for(planner: Planner, frame: Frame) -> Command:
    """The planner's command, or a stop naming why the frame is unusable."""
    if frame.error:
        planner.reset()  # stale smoothing state must not carry over a gap
        return Command.stop(frame.error)
    return planner.step(frame.depth, frame.rgb, frame.stamp_s)  # type: ignore[arg-type]


def drive(
    source: FrameSource | Iterable[Frame],
    planner: Planner,
    on_command: Callable[[Frame, Command], None],
    max_frames: int | None = None,
) -> DriveStats:
    """Run ``planner`` over ``source``; closed-loop sources get each command back."""
    stats = DriveStats()
    feedback = getattr(source, "feedback", None)
    for frame in source:
        cmd = command_for(planner, frame)
        stats.frames += 1
        stats.elapsed_s += cmd.elapsed_s
        stats.sources[cmd.source.value] += 1
        if cmd.is_stop:
            stats.stops += 1
            stats.stop_reasons[cmd.reason] += 1
        on_command(frame, cmd)
        if feedback is not None:
            feedback(cmd)
        if max_frames is not None and stats.frames >= max_frames:
            break
    return stats
