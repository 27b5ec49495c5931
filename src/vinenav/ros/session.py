"""What a node does between messages, without ROS: decode, pair, plan, guard, report.

Both nodes (ROS 1 and ROS 2) copy each message into :class:`ImageFields`, hand it to
:meth:`PlannerSession.on_image` and publish the :class:`Output` that comes back
(:mod:`vinenav.ros.messages` says what goes in which field); a timer calls
:meth:`PlannerSession.tick` for the watchdog. Parameter changes go through
:meth:`PlannerSession.apply_params` and diagnostics come from :meth:`PlannerSession.health`.
Every fault becomes a stop command with its reason, logged once per second at most;
nothing here raises into a callback.
"""

from __future__ import annotations

import contextlib
import json
import math
import re
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vinenav.core.frames import check_rgb
from vinenav.core.planner import Planner
from vinenav.core.types import Classifier, Command, MountState, Source
from vinenav.errors import FrameError
from vinenav.factory import create_planner
from vinenav.io.images import ImageError, ImageFields, depth_from_image, rgb_from_image
from vinenav.io.pairing import Pairer, Stream
from vinenav.io.sources import Frame
from vinenav.ros.params import NodeConfig, ParamState
from vinenav.ros.watchdog import Watchdog
from vinenav.viz.overlay import debug_image

#: log(level, text) with level "debug" | "info" | "warn" | "error"
LogFn = Callable[[str, str], None]
Loader = Callable[[str], Classifier | None]

OK, WARN, ERROR = 0, 1, 2  # diagnostic_msgs/DiagnosticStatus levels


@dataclass(frozen=True)
class Output:
    """A command to publish; ``stamp_s`` is the frames' time (None: stamp it now)."""

    command: Command
    stamp_s: float | None = None
    debug_rgb: np.ndarray | None = None


@dataclass(frozen=True)
class Health:
    """A diagnostics status: level (OK/WARN/ERROR), a message and key/value pairs."""

    level: int
    message: str
    values: list[tuple[str, str]]


@dataclass
class _Counters:
    depth: int = 0
    color: int = 0
    pairs: int = 0
    faults: int = 0
    stops: int = 0
    last_fault: str = ""
    last_fault_s: float = -math.inf
    window_pairs: int = 0
    window_start_s: float = 0.0
    rate_hz: float = 0.0
    logged: dict[str, float] = field(default_factory=dict)


class PlannerSession:
    """The planner behind a node: one per node, fed from its callbacks (one at a time).

    ``params`` are the node's parameters as the middleware holds them; ``config_error``
    (e.g. an unreadable parameter file) keeps the robot stopped like a bad parameter does.
    """

    def __init__(
        self,
        params: ParamState,
        now_s: float,
        log: LogFn,
        loader: Loader | None = None,
        config_error: str | None = None,
    ) -> None:
        self._log = log
        self._loader = loader
        self.params = params
        self._config = config = params.config
        self.config_error = config_error or params.error
        self.model_error: str | None = None
        self._count = _Counters(window_start_s=now_s)
        self._last: Command | None = None
        self._mount: MountState | None = None  # the last planned command's (stops have none)
        # The robot must not act on a time base that jumped: out of order is a stop.
        self._pairer = Pairer(config.ros.pair_slop_s, on_out_of_order="fault")
        self.watchdog = Watchdog(config.ros.watchdog_timeout_s, started_s=now_s)
        self._planner = self._make_planner()
        if self.config_error:
            self._say(
                "config",
                "error",
                f"invalid configuration, the robot stays stopped: {self.config_error}",
            )

    # -- configuration --------------------------------------------------------------------

    @property
    def config(self) -> NodeConfig:
        return self._config

    def apply_params(self, changes: Mapping[str, Any]) -> str | None:
        """A parameter change from the middleware, by flat dotted name (names that are not
        vinenav's, such as ``use_sim_time``, are the middleware's business and ignored):
        the reason it was refused, or None once it applies. Both outcomes are logged."""
        ours = {k: v for k, v in changes.items() if k in self.params.flat}
        if not ours:
            return None
        reason = self.params.propose(ours)
        if reason is not None:
            self._say("params", "warn", f"parameter change refused: {reason}", throttle=False)
            return reason
        if self.params.error is None:
            self.reconfigure(self.params.config)
        else:  # accepted, but an older bad value still keeps the robot stopped
            self.config_error = self.params.error
        self._say(
            "params", "info", "parameters set: " + json.dumps(ours, default=str), throttle=False
        )
        return None

    def reconfigure(self, config: NodeConfig) -> None:
        """Run with a new (validated) configuration from now on."""
        old = self._config
        self._config = config
        self.config_error = None
        reload = (old.planner.planner.model, old.planner.planner.mode) != (
            config.planner.planner.model,
            config.planner.planner.mode,
        )
        if reload or self.model_error:
            self._planner = self._make_planner()
        elif config.planner != old.planner:  # same model: keep the loaded classifier
            self._planner = self._make_planner(self._planner.classifier)
        if config.ros.pair_slop_s != old.ros.pair_slop_s:
            self._pairer.slop_s = config.ros.pair_slop_s
        self.watchdog.timeout_s = config.ros.watchdog_timeout_s

    def _make_planner(self, classifier: Classifier | None = None) -> Planner:
        """The planner (vinenav.factory): a missing or broken model keeps the robot stopped."""
        planner = create_planner(
            self._config.planner, model=classifier, on_missing_model="stop", loader=self._loader
        )
        self.model_error = planner.model_problem
        if self.model_error:
            self._say("model", "error", f"{self.model_error}; the robot stays stopped")
        elif planner.mode != "depth" and classifier is None:
            clf = planner.classifier
            self._say("model", "info", f"model: {clf!r}" if clf else "no model")
        return planner

    # -- frames ---------------------------------------------------------------------------

    def on_image(self, stream: Stream, img: ImageFields, now_s: float) -> Output | None:
        """One depth or colour message; the command it gives, or None while waiting for its pair."""
        try:
            return self._on_image(stream, img, now_s)
        except Exception as exc:  # noqa: BLE001 - last line of defence: stop, never crash
            return self._fault("internal", f"internal error on a {stream} frame: {exc!r}", img)

    def _on_image(self, stream: Stream, img: ImageFields, now_s: float) -> Output | None:
        try:
            if stream == "depth":
                array = depth_from_image(img, self._config.planner.camera.max_depth_mm)
            else:
                array = rgb_from_image(img)
        except ImageError as exc:
            return self._fault(stream, str(exc), img)
        if not math.isfinite(img.stamp_s):
            return self._fault(stream, f"{stream} frame: stamp {img.stamp_s} is not finite", img)
        if stream == "depth":
            self._count.depth += 1
        else:
            self._count.color += 1
        pair = self._pairer.push(stream, img.stamp_s, array)
        if pair is not None and pair.error:
            return self._fault(stream, pair.error, img)
        self.watchdog.feed(stream, now_s)
        if pair is None:
            return None
        return self._plan(pair, now_s)

    def _plan(self, pair: Frame, now_s: float) -> Output:
        depth, rgb = pair.depth, pair.rgb
        assert depth is not None and rgb is not None  # a pair without error has both
        try:
            check_rgb(rgb, depth.shape[:2])
        except FrameError as exc:
            # Planner.step's reason for these frames, so replay and the API give the same one
            return self._fault("size", f"bad frame: {exc}", stamp_s=pair.stamp_s)
        self._count.pairs += 1
        self._count.window_pairs += 1
        if self.watchdog.expired:
            self._say("watchdog", "info", "frames are back", throttle=False)
            self.watchdog.expired = False
        self.watchdog.paired(now_s)
        blocked = self.config_error or self.model_error
        if blocked:
            cmd = Command.stop(blocked)
        else:  # Planner.step never raises and never gives a non-finite command
            cmd = self._planner.step(depth, rgb, stamp_s=pair.stamp_s)
            self._mount = cmd.mount or self._mount
        self._note(cmd)
        debug = None
        if self._config.ros.publish_debug_image:
            debug = debug_image(rgb, cmd, depth, self._config.planner.camera.max_depth_mm)
        return Output(cmd, pair.stamp_s, debug)

    def tick(self, now_s: float) -> Output | None:
        """The watchdog: a stop while the newest frames are too old, else None."""
        was = self.watchdog.expired
        reason = self.watchdog.check(now_s)
        if reason is None:
            return None
        if not was:
            self._planner.reset()
            self._say("watchdog", "warn", reason, throttle=False)
        cmd = Command.stop(reason)
        self._note(cmd, quiet=True)
        return Output(cmd)

    def stop(self, reason: str) -> Output:
        """A stop for reasons of the node's own (shutdown)."""
        cmd = Command.stop(reason)
        self._note(cmd, quiet=True)
        self._say("stop", "info", reason, throttle=False)
        return Output(cmd)

    # -- bookkeeping ----------------------------------------------------------------------

    def _fault(
        self, key: str, reason: str, img: ImageFields | None = None, stamp_s: float | None = None
    ) -> Output:
        self._count.faults += 1
        self._count.last_fault = reason
        self._count.last_fault_s = time.monotonic()
        self._planner.reset()
        # Throttled per kind of fault (numbers aside), so a new kind is logged at once.
        self._say(
            f"fault:{key}:{re.sub(r'[0-9.]+', '#', reason)}", "warn", f"{reason}: zero velocity"
        )
        cmd = Command.stop(reason)
        self._note(cmd, quiet=True)
        if stamp_s is None and img is not None and math.isfinite(img.stamp_s):
            stamp_s = img.stamp_s
        return Output(cmd, stamp_s)

    def _note(self, cmd: Command, quiet: bool = False) -> None:
        last = self._last
        if cmd.is_stop:
            self._count.stops += 1
        if not quiet and (last is None or last.source != cmd.source):
            self._say("source", "info", f"source {cmd.source.value}: {cmd.reason}", throttle=False)
        self._last = cmd

    def _say(self, key: str, level: str, text: str, throttle: bool = True) -> None:
        now = time.monotonic()
        if throttle and now - self._count.logged.get(key, -math.inf) < 1.0:
            return
        self._count.logged[key] = now
        with contextlib.suppress(Exception):  # a broken logger must not block the stop command
            self._log(level, text)

    @property
    def last_command(self) -> Command | None:
        return self._last

    def health(self, now_s: float) -> Health:
        """Diagnostics since the previous call (the rate) and overall."""
        c = self._count
        span = now_s - c.window_start_s
        if span > 0:
            c.rate_hz = c.window_pairs / span
        c.window_pairs, c.window_start_s = 0, now_s
        last = self._last
        values: list[tuple[str, Any]] = [
            ("depth frames", c.depth),
            ("color frames", c.color),
            ("pairs", c.pairs),
            ("pair rate (Hz)", f"{c.rate_hz:.1f}"),
            ("faults", c.faults),
            ("stops", c.stops),
            ("last fault", c.last_fault or "-"),
            ("source", last.source.value if last else "-"),
            ("reason", last.reason if last else "-"),
            ("mount", _mount_text(self._mount)),
            ("mode", self._config.planner.planner.mode),
            ("model", self._config.planner.planner.model),
            ("watchdog timeout (s)", self._config.ros.watchdog_timeout_s),
        ]
        if self.config_error:
            level, message = ERROR, f"invalid configuration: {self.config_error}"
        elif self.model_error:
            level, message = ERROR, self.model_error
        elif self.watchdog.expired:
            level, message = ERROR, last.reason if last else "watchdog"
        elif time.monotonic() - c.last_fault_s < 2.0:
            level, message = WARN, c.last_fault
        elif last is not None and last.source == Source.STOP:
            level, message = WARN, last.reason
        else:
            level, message = OK, f"running ({last.source.value})" if last else "waiting for frames"
        return Health(level, message, [(k, str(v)) for k, v in values])


def _mount_text(m: MountState | None) -> str:
    """The camera mount the planner last used, for diagnostics."""
    if m is None:
        return "-"
    how = "estimated from the ground" if m.estimated else "configured"
    return (
        f"{m.height_m:.3f} m, pitch {m.pitch_deg:+.2f} deg, roll {m.roll_deg:+.2f} deg "
        f"({how}; {m.fits} fits, {m.rejected} refused)"
    )
