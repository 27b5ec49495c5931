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
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from vinenav.core.block import BlockFollower
from vinenav.core.camera import CameraMount, Intrinsics, scaled
from vinenav.core.frames import check_rgb
from vinenav.core.planner import Planner
from vinenav.core.types import Classifier, Command, MountState, Source
from vinenav.errors import ConfigError, FrameError
from vinenav.factory import create_planner
from vinenav.io.camera_info import as_record, intrinsics_from_message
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

#: The state's reason while the node is switched off (``~/enable``).
DISABLED = "disabled (~/enable): nothing published on the command topic"


@dataclass(frozen=True)
class Output:
    """A command to publish; ``stamp_s`` is the frames' time (None: stamp it now).

    ``drive`` False: the node is disabled, so only the state goes out (not the command, the
    telemetry or the debug image). ``info`` goes into the state JSON next to the command.
    """

    command: Command
    stamp_s: float | None = None
    debug_rgb: np.ndarray | None = None
    drive: bool = True
    info: Mapping[str, Any] = field(default_factory=dict)
    #: on the one frame a row end is declared: the node's row ends so far (else None)
    row_end: int | None = None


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
    row_ends: int = 0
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
        #: whole-block driving (ros.block_follow) on the newest odometry pose (x, y, yaw)
        self._odom: tuple[float, float, float] | None = None
        self._block = BlockFollower(self._planner) if config.ros.block_follow else None
        #: False: disabled (``~/enable``): frames give a state, never a command.
        self.enabled = config.ros.start_enabled
        self._camera_info: Intrinsics | None = None
        self._camera_info_frame = ""
        self._frame_ids: dict[str, str] = {"depth": "", "color": ""}
        self._scaled_note: tuple[int, int, int, int] | None = None  # (info, frame) sizes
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
        if self._block is not None and self._block.planner is not self._planner:
            # a new planner (new settings) means a new block from its first row
            self._block = BlockFollower(self._planner)
            self._say("block", "warn", "planner settings changed: the block starts over", False)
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
            out = self._on_image(stream, img, now_s)
        except Exception as exc:  # noqa: BLE001 - last line of defence: stop, never crash
            out = self._fault("internal", f"internal error on a {stream} frame: {exc!r}", img)
        if out is not None and not self.enabled:
            # Switched off: the state says why (a fault's reason too), the command stays away.
            out = replace(out, drive=False, debug_rgb=None)
        return out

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
        self._frame_ids[stream] = img.frame_id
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
        contradiction = self._frame_contradiction()
        if contradiction:
            return self._fault("frames", contradiction, stamp_s=pair.stamp_s)
        intr = self._intrinsics(depth.shape[1], depth.shape[0])
        info: dict[str, Any] = {"intrinsics": self._intrinsics_record(intr)}
        if not self.enabled:  # nothing to plan for: no command will go out
            return Output(Command.stop(DISABLED), pair.stamp_s, drive=False, info=info)
        blocked = self.config_error or self.model_error
        if blocked:
            cmd = Command.stop(blocked)
        else:  # Planner.step never raises and never gives a non-finite command
            if self._block is not None:  # never raises either
                cmd = self._block.step(depth, rgb, pair.stamp_s, intr, odom=self._odom)
            else:
                cmd = self._planner.step(depth, rgb, stamp_s=pair.stamp_s, intrinsics=intr)
            self._mount = cmd.mount or self._mount
        self._note(cmd)
        row_end = None
        if cmd.row_end is not None and cmd.row_end.event:
            self._count.row_ends += 1
            row_end = self._count.row_ends
            self._say("row_end", "info", f"row end {row_end}: {cmd.row_end.as_dict()}", False)
        debug = None
        if self._config.ros.publish_debug_image:
            debug = debug_image(rgb, cmd, depth, self._config.planner.camera.max_depth_mm)
        if cmd.block is not None:
            info["block"] = cmd.block.as_dict()
        return Output(cmd, pair.stamp_s, debug, info=info, row_end=row_end)

    def on_odometry(self, x_m: float, y_m: float, yaw_rad: float) -> None:
        """The wheel odometry's newest pose (nav_msgs/Odometry), for whole-block driving."""
        self._odom = (float(x_m), float(y_m), float(yaw_rad))

    # -- camera geometry ------------------------------------------------------------------

    def on_camera_info(self, msg: Any) -> str | None:
        """A sensor_msgs/CameraInfo (ROS 1 or ROS 2) of the depth stream: its intrinsics are
        used from the next frame on (with ``ros.use_camera_info``). The reason it was not
        taken, or None."""
        if not self._config.ros.use_camera_info:
            return None
        try:
            intr = intrinsics_from_message(msg)
        except ConfigError as exc:
            reason = f"camera_info ignored: {exc}"
            self._say("camera_info:bad", "warn", reason)
            return reason
        frame_id = str(getattr(getattr(msg, "header", None), "frame_id", "") or "")
        if intr != self._camera_info:
            self._say(
                "camera_info",
                "info",
                f"intrinsics from camera_info ({frame_id or 'no frame_id'}): fx {intr.fx:.2f} "
                f"fy {intr.fy:.2f} cx {intr.cx:.2f} cy {intr.cy:.2f} at "
                f"{intr.width}x{intr.height}",
                throttle=False,
            )
        self._camera_info, self._camera_info_frame = intr, frame_id
        return None

    def _intrinsics(self, width: int, height: int) -> Intrinsics | None:
        """The depth frame's intrinsics: the camera_info's, scaled to the frame where its size
        differs; None (the planner's configured ones) before any camera_info."""
        info = self._camera_info
        if info is None or not self._config.ros.use_camera_info:
            return None
        if (info.width, info.height) == (width, height):
            return info
        if self._scaled_note != (info.width, info.height, width, height):
            self._scaled_note = (info.width, info.height, width, height)
            sx, sy = width / info.width, height / info.height
            aspect = (
                ""
                if math.isclose(sx, sy, rel_tol=1e-3)
                else (
                    "; the aspect ratios differ, so this camera_info is likely another stream "
                    "profile's: point ros.camera_info_topic at the planned stream's"
                )
            )
            self._say(
                "camera_info:scaled",
                "warn" if aspect else "info",
                f"camera_info is {info.width}x{info.height}, the depth frames "
                f"{width}x{height}: intrinsics scaled by {sx:.3f} x {sy:.3f}{aspect}",
                throttle=False,
            )
        return scaled(info, width, height)

    def _intrinsics_record(self, intr: Intrinsics | None) -> dict[str, Any]:
        if intr is not None:
            return as_record(intr, "camera_info")
        cam = self._config.planner.camera
        configured = cam.color if cam.aligned else cam.depth
        return as_record(configured, "camera.color" if cam.aligned else "camera.depth")

    def _frame_contradiction(self) -> str | None:
        """Why the frames' frame_ids contradict ``camera.aligned`` (None: they agree, or a
        driver left them empty). realsense-ros stamps aligned depth with the colour frame."""
        depth_id, color_id = self._frame_ids["depth"], self._frame_ids["color"]
        aligned = self._config.planner.camera.aligned
        if depth_id and color_id:
            if aligned and depth_id != color_id:
                return (
                    f"depth frame_id '{depth_id}' is not the colour's '{color_id}', but "
                    "camera.aligned is true: subscribe to the aligned depth "
                    "(align_depth.enable:=true) or set camera.aligned false"
                )
            if not aligned and depth_id == color_id:
                return (
                    f"depth and colour share frame_id '{depth_id}' (aligned depth), but "
                    "camera.aligned is false: set camera.aligned true"
                )
        info_id = self._camera_info_frame
        if self._intrinsics_used() and info_id and depth_id and info_id != depth_id:
            return (
                f"camera_info frame_id '{info_id}' is not the depth frame's '{depth_id}': "
                "point ros.camera_info_topic at the depth stream's camera_info"
            )
        return None

    def _intrinsics_used(self) -> bool:
        return self._camera_info is not None and self._config.ros.use_camera_info

    def use_mount(self, mount: CameraMount, where: str) -> None:
        """The camera mount from TF (``where`` names the transform): the configured mount
        from now on, still checked against the ground when camera.mount_estimate is on."""
        planner = self._config.planner
        if planner.camera.mount == mount:
            return
        camera = replace(planner.camera, mount=mount)
        self.reconfigure(replace(self._config, planner=replace(planner, camera=camera)))
        self._say(
            "mount",
            "info",
            f"camera mount from TF {where}: {mount.height_m:.3f} m high, pitch "
            f"{mount.pitch_deg:+.2f} deg, roll {mount.roll_deg:+.2f} deg, "
            f"{mount.forward_m:+.3f} m ahead, {mount.lateral_m:+.3f} m left",
            throttle=False,
        )

    def reset_planner(self) -> None:
        """Forget shaping and frozen-camera state (a pause: deactivated, disabled)."""
        self._planner.reset()

    @property
    def block(self) -> BlockFollower | None:
        return self._block

    # -- the switch -----------------------------------------------------------------------

    def set_enabled(
        self, on: bool, now_s: float, why: str = "~/enable"
    ) -> tuple[Output | None, str]:
        """Switch driving on or off. Switching off gives one last zero command (the hand-off:
        the robot is left standing, not coasting on the last command), then the node
        publishes nothing on the command topic; switching on starts from a reset planner.
        Returns that zero (or None) and what happened, for the service's answer."""
        if on == self.enabled:
            return None, f"already {'enabled' if on else 'disabled'}"
        self.enabled = on
        if on:
            self._planner.reset()
            if self._block is not None:
                self._block.reset()  # a new block from its first row
                self._say("block", "info", f"block started: {self._block.state.text()}", False)
            self.watchdog.expired = False
            self.watchdog.paired(now_s)  # a pair is due within the timeout from now
            self._say("enable", "info", f"enabled by {why}", throttle=False)
            return None, "enabled"
        self._say("enable", "info", f"disabled by {why}", throttle=False)
        cmd = Command.stop(f"disabled by {why}")
        self._note(cmd, quiet=True)
        return Output(cmd), "disabled"

    def tick(self, now_s: float) -> Output | None:
        """The watchdog: a stop while the newest frames are too old, else None (always None
        while disabled: the node must not own the command topic then)."""
        if not self.enabled:
            return None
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
        return Output(cmd, drive=self.enabled)  # disabled: nothing on the command topic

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
            ("enabled", self.enabled),
            ("row ends", c.row_ends),
            ("intrinsics", "camera_info" if self._intrinsics_used() else "parameters"),
        ]
        if self.config_error:
            level, message = ERROR, f"invalid configuration: {self.config_error}"
        elif self.model_error:
            level, message = ERROR, self.model_error
        elif self.watchdog.expired:
            level, message = ERROR, last.reason if last else "watchdog"
        elif time.monotonic() - c.last_fault_s < 2.0:
            level, message = WARN, c.last_fault
        elif not self.enabled:
            level, message = OK, "disabled (~/enable)"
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
