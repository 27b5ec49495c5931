"""THE loop: frames in, one fail-safe command per frame out, to a sink and back to the source.

Every way of running the planner over frames goes through :func:`drive`: ``vinenav replay``
(a bag), ``vinenav run`` (a RealSense, a recording or the simulator), ``vinenav sim``'s
episodes (:func:`vinenav.sim.evaluate.run_episode`, recorded by the environment's
:class:`~vinenav.sim.wrappers.EpisodeRecorder`) and field learning.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from vinenav.core.block import BlockFollower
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


def command_for(planner: Planner | BlockFollower, frame: Frame) -> Command:
    """The planner's command, or a stop naming why the frame is unusable. A
    :class:`BlockFollower` gets the frame's odometry too."""
    if frame.error:
        if isinstance(planner, BlockFollower):
            planner.planner.reset()  # the block's progress stays; the smoothing does not
        else:
            planner.reset()  # stale smoothing state must not carry over a gap
        return Command.stop(frame.error)
    if isinstance(planner, BlockFollower):
        return planner.step(
            frame.depth,  # type: ignore[arg-type]
            frame.rgb,
            frame.stamp_s,
            frame.intrinsics,
            frame.odom,
        )
    return planner.step(frame.depth, frame.rgb, frame.stamp_s, frame.intrinsics)  # type: ignore[arg-type]


def drive(
    source: FrameSource | Iterable[Frame],
    planner: Planner | BlockFollower,
    on_command: Callable[[Frame, Command], None] | None = None,
    max_frames: int | None = None,
    *,
    override: Callable[[Frame, Command], Command] | None = None,
    until: Callable[[], bool] | None = None,
) -> DriveStats:
    """Run ``planner`` (or a :class:`BlockFollower`) over ``source`` from a clean state.

    Per frame: the planner's command (or a stop for an unusable frame) goes to
    ``on_command``; a closed-loop source then gets it back through ``feedback`` -- or the
    command ``override`` returns instead (the field-learning perturbations). The loop ends
    with the source, after ``max_frames`` frames, or once ``until()`` is true.
    """
    stats = DriveStats()
    feedback = getattr(source, "feedback", None)
    planner.reset()  # nothing carries over from an earlier run or episode
    for frame in source:
        cmd = command_for(planner, frame)
        stats.frames += 1
        stats.elapsed_s += cmd.elapsed_s
        stats.sources[cmd.source.value] += 1
        if cmd.is_stop:
            stats.stops += 1
            stats.stop_reasons[cmd.reason] += 1
        if on_command is not None:
            on_command(frame, cmd)
        if feedback is not None:
            feedback(cmd if override is None else override(frame, cmd))
        if max_frames is not None and stats.frames >= max_frames:
            break
        if until is not None and until():
            break
    return stats
