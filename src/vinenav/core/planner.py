"""The dual-layer local planner: obstacle stop -> depth window -> CNN backup -> stop.

On the depth path the paper's control law gets the lane-centring term of
:mod:`vinenav.core.lane` (``lane.gain_rad_s_per_m`` = 0: the paper's controller alone).

numpy/OpenCV only: the classifier is injected (an ONNX Runtime one in production, a test
double in the unit tests), so importing the planner never loads torch, ROS or onnxruntime.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import replace
from functools import lru_cache
from typing import Any, cast

import numpy as np

from vinenav.core.backup import LaneMemory, row_gate
from vinenav.core.camera import Intrinsics, frame_intrinsics, scaled
from vinenav.core.control import class_command, control_law
from vinenav.core.detector import detect_window
from vinenav.core.frames import (
    check_depth,
    check_frame_size,
    check_rgb,
    depth_mm,
    stamp_seconds,
)
from vinenav.core.frozen import FrozenCamera
from vinenav.core.ground import MountTracker
from vinenav.core.lane import LaneEstimate, centring_rad_s, estimate_lane
from vinenav.core.obstacle import check_obstacle
from vinenav.core.rowend import RowEndTracker, RunOut
from vinenav.core.settings import ControlConfig, VinenavConfig
from vinenav.core.shaping import CommandShaper
from vinenav.core.stages import StageClock
from vinenav.core.types import (
    LABELS,
    Classifier,
    Command,
    Detection,
    HeadingClassifier,
    Prediction,
    RowEnd,
    Source,
)
from vinenav.core.vanishing import row_prediction
from vinenav.errors import FrameError

log = logging.getLogger(__name__)

OBSTACLE = "obstacle"
NO_CLASSIFIER = "no classifier"


class Planner:
    """Per frame pair (depth, RGB), one :class:`Command`."""

    def __init__(self, config: VinenavConfig, classifier: Classifier | None = None) -> None:
        self.config = config
        self.classifier = classifier
        self.mode = config.planner.mode
        self.shaper = CommandShaper(config.control)
        self.frozen = FrozenCamera(config.planner.max_frozen_s)
        self.last_detection: Detection | None = None
        self.last_lane: LaneEstimate | None = None
        #: The camera mount in use: the configured one, checked against the ground.
        self.ground = MountTracker(config.camera.mount, config.camera.mount_estimate)
        #: Where the lane walls end ahead, one event per row (vinenav.core.rowend).
        self.row_end = RowEndTracker(config.row_end)
        #: The backup's heading and lane offset beyond one frame (vinenav.core.backup).
        self.backup = LaneMemory(config.cnn.depth_filter)
        #: Single-row mode past the row-end event (vinenav.core.rowend.RunOut).
        self.run_out = RunOut(config.row_end)
        self._said_intrinsics = False
        self._fx_last: tuple[Intrinsics, int, int, float] | None = None
        self._typed_classifier: object = None
        self._has_infer = False
        #: Per-stage timing for the benchmarks (vinenav.core.stages); None: not timed.
        self.stage_clock: StageClock | None = None
        #: Why the configured classifier is absent, if it is (set by vinenav.factory).
        self.model_problem: str | None = None
        if classifier is not None and tuple(classifier.labels) != LABELS:
            raise ValueError(f"classifier labels {tuple(classifier.labels)} differ from {LABELS}")

    def reset(self) -> None:
        """Forget smoothing, acceleration, frozen-camera state and the mount estimate (e.g.
        after a pause), so the same frames give the same commands whatever came before."""
        self.shaper.reset()
        self.frozen.reset()
        self.ground.reset()
        self.row_end.reset()
        self.backup.reset()
        self.run_out.reset()

    def plan_still(self, depth: np.ndarray, intrinsics: Intrinsics | None = None) -> Command:
        """The command for one independent still (a depth PNG, a benchmark scene): no
        shaping, frozen-camera or mount state from earlier frames, stamp 0, no colour; raises
        :class:`FrameError` like :meth:`plan`."""
        self.reset()
        return self.plan(depth, None, stamp_s=0.0, intrinsics=intrinsics)

    def intrinsics_for(self, given: Intrinsics | None) -> Intrinsics:
        """The frame's intrinsics: ``given`` (a recording's camera_info, the command line),
        else the configured ones (``camera.color`` when ``camera.aligned``, else
        ``camera.depth``), logged once per planner."""
        if given is not None:
            return given
        intr = frame_intrinsics(self.config.camera)
        if not self._said_intrinsics:
            self._said_intrinsics = True
            which = (
                "camera.color (camera.aligned)" if self.config.camera.aligned else "camera.depth"
            )
            log.info(
                "no intrinsics came with the frames: the planner uses the configured %s, "
                "fx %.2f fy %.2f cx %.2f cy %.2f at %dx%d",
                which,
                intr.fx,
                intr.fy,
                intr.cx,
                intr.cy,
                intr.width,
                intr.height,
            )
        return intr

    def plan(
        self,
        depth: np.ndarray,
        rgb: np.ndarray | None = None,
        stamp_s: object = None,
        intrinsics: Intrinsics | None = None,
    ) -> Command:
        """The command for one frame pair; raises :class:`FrameError` on bad input (and only
        that: a bad frame, a frame beyond the limits, a stamp that is not a time).

        ``depth`` is uint16 mm or float metres, converted by
        :func:`vinenav.core.frames.depth_mm` (beyond range, NaN, inf, <= 0: no reading).
        ``stamp_s`` (None: the monotonic clock) is read by
        :func:`vinenav.core.frames.stamp_seconds` (numbers, ROS times, ``np.datetime64`` ...).
        ``intrinsics`` are the depth frame's (scaled to its size where they differ); None:
        the configured ones (:meth:`intrinsics_for`). Every command is within the control
        limits (:func:`bounded`)."""
        start = time.perf_counter()
        clock = self.stage_clock
        if clock is not None:
            clock.start(start)
        stamp, depth = self._inputs(depth, rgb, stamp_s)
        self.backup.advance(stamp)
        frozen = self.frozen.check(depth, rgb, stamp, time.monotonic())
        intr = self.intrinsics_for(intrinsics)
        if clock is not None:
            clock.mark("frames")
        cmd = (
            Command.stop(frozen) if frozen else self._run_out(self._decide(depth, rgb, intr), stamp)
        )
        lin, ang, reason = cmd.linear_m_s, cmd.angular_rad_s, cmd.reason
        if cmd.is_stop:
            self.shaper.stopped(stamp)
        else:
            lin, ang = self.shaper(lin, ang, stamp)
            _check_finite(lin, ang)
        lin, ang, reason = _clamped(lin, ang, reason, self.config.control)
        self.run_out.sent(lin, stamp)
        if clock is not None:
            clock.mark("shaping_telemetry")
        row_end = self._row_end(depth, intr, measure=not frozen)
        if clock is not None:
            clock.mark("row_end")
        lateral, heading = self._telemetry(cmd, depth, intr)
        # One Command per frame: dataclasses.replace costs ~3 us a call on this path.
        out = Command(
            lin,
            ang,
            cmd.source,
            reason,
            cmd.d_px,
            cmd.window,
            cmd.probabilities,
            time.perf_counter() - start,
            self.ground.state,
            row_end,
            lateral,
            heading,
            cmd.block,
        )
        self.backup.observe(out)
        if clock is not None:
            clock.mark("shaping_telemetry")
            clock.stop()
        return out

    def _row_end(self, depth_mm: np.ndarray, intr: Intrinsics, measure: bool) -> RowEnd | None:
        """The row-end state (a frozen frame is not measured again)."""
        if not self.config.row_end.enabled:
            return None
        if not measure:
            return self.row_end.state
        return self.row_end.update(depth_mm, intr, self.ground.mount)

    def _run_out(self, cmd: Command, stamp: float) -> Command:
        """Past the row-end event, the run-out to the row end and the stop there."""
        if not self.config.row_end.enabled:
            return cmd
        return self.run_out.apply(cmd, self.row_end.state, stamp)

    def _telemetry(
        self, cmd: Command, depth_mm: np.ndarray, intr: Intrinsics
    ) -> tuple[float | None, float | None]:
        """The lane offset and the heading error towards the row end (REP 103 signs)."""
        lateral = None
        lane = self.last_lane
        if lane is not None and cmd.source == Source.DEPTH:
            m = self.ground.mount
            # The centre at the base footprint centre, right of it = the robot left of it.
            lateral = lane.centre_at(-m.forward_m) - m.lateral_m
        heading = None
        if cmd.d_px is not None:
            fx = self._frame_fx(intr, depth_mm.shape[1], depth_mm.shape[0])
            heading = -math.atan(cmd.d_px / fx)  # d > 0: the row end lies right
        return lateral, heading

    def _frame_fx(self, intr: Intrinsics, width_px: int, height_px: int) -> float:
        """The focal length of ``intr`` scaled to a frame's size, kept for the last
        intrinsics object and size (hashing the intrinsics per frame costs more)."""
        last = self._fx_last
        if last is not None and last[0] is intr and last[1] == width_px and last[2] == height_px:
            return last[3]
        fx = _frame_fx(intr, width_px, height_px)
        self._fx_last = (intr, width_px, height_px, fx)
        return fx

    def step(
        self,
        depth: np.ndarray,
        rgb: np.ndarray | None = None,
        stamp_s: object = None,
        intrinsics: Intrinsics | None = None,
    ) -> Command:
        """Like :meth:`plan`, but never raises: any problem is a stop with its reason."""
        start = time.perf_counter()
        try:
            return self.plan(depth, rgb, stamp_s, intrinsics)
        except FrameError as exc:
            reason = f"bad frame: {exc}"
        except Exception as exc:  # noqa: BLE001 - the control loop must never die
            reason = f"planner error: {type(exc).__name__}: {exc}"
        try:
            stamp: float | None = time.monotonic() if stamp_s is None else stamp_seconds(stamp_s)
        except FrameError:
            stamp = None  # keep the shaper's last stamp: the next dt is measured from it
        self.shaper.stopped(stamp)
        stop = Command.stop(reason, elapsed_s=time.perf_counter() - start)
        self.backup.observe(stop)  # the lane memory dead-reckons with what the wheels got
        return stop

    def _inputs(self, depth: object, rgb: object, stamp_s: object) -> tuple[float, np.ndarray]:
        """The stamp in seconds and the planner's depth; FrameError for anything wrong."""
        try:
            stamp = time.monotonic() if stamp_s is None else stamp_seconds(stamp_s)
            arr = check_depth(depth)
            check_frame_size(arr.shape, self.config.planner.max_frame_pixels)
            mm = depth_mm(arr, self.config.camera.max_depth_mm)
            if rgb is not None:
                check_rgb(rgb, mm.shape)
        except FrameError:
            raise
        except (TypeError, ValueError) as exc:  # an array-like numpy cannot read as a frame
            raise FrameError(f"frame cannot be read: {type(exc).__name__}: {exc}") from exc
        return stamp, mm

    def _decide(self, depth_mm: np.ndarray, rgb: np.ndarray | None, intr: Intrinsics) -> Command:
        cfg = self.config
        clock = self.stage_clock
        mount = self.ground.update(depth_mm, intr)
        if clock is not None:
            clock.mark("mount")
        estimated = cfg.camera.mount_estimate.enabled
        stop, near = check_obstacle(depth_mm, cfg.obstacle, intr, mount, estimated)
        if clock is not None:
            clock.mark("obstacle")
        if stop:
            return Command.stop(OBSTACLE, source=Source.OBSTACLE)
        why = "depth layer off"
        if self.mode in ("dual", "depth"):
            det = detect_window(depth_mm, cfg.detector, cfg.camera.max_depth_mm, intr, mount)
            self.last_detection = det
            if clock is not None:
                clock.mark("detector")
            if det.window is not None:
                lin, ang = control_law(det.window.d_px, depth_mm.shape[1], cfg.control)
                ang, reason = self._centre(depth_mm, ang, det.reason, intr)
                if clock is not None:
                    clock.mark("law_lane")
                return Command(lin, ang, Source.DEPTH, reason, det.window.d_px, det.window)
            why = det.reason
            if self.mode == "depth":
                return Command.stop(why)
        cmd = self._backup(rgb, why, intr)
        if clock is not None:
            clock.mark("backup")
        return cmd

    def _centre(
        self, depth_mm: np.ndarray, angular: float, reason: str, intr: Intrinsics
    ) -> tuple[float, str]:
        """Add the lane-centring term (off when its gain is 0), within the angular limit."""
        cfg = self.config
        self.last_lane = None
        if cfg.lane.gain_rad_s_per_m == 0.0:
            return angular, reason
        lane = estimate_lane(depth_mm, cfg.lane, intr, self.ground.mount)
        self.last_lane = lane
        if lane is None:
            return angular, f"{reason}; lane walls not seen"
        limit = cfg.control.max_angular_rad_s
        total = angular + centring_rad_s(lane, cfg.lane)
        total = min(max(total, -limit), limit)
        return total, f"{reason}; lane centre {lane.centre_m:+.2f} m at {lane.range_m:.1f} m"

    def _backup(self, rgb: np.ndarray | None, why: str, intr: Intrinsics) -> Command:
        alone = self.config.cnn.cue == "alone"
        if self.classifier is None and not alone:
            return Command.stop(why if self.mode == "dual" else NO_CLASSIFIER)
        if rgb is None:
            return Command.stop(f"{why}; no RGB frame for the classifier")
        net = None if alone or self.classifier is None else self._predict(rgb)
        # The cue measures in the colour frame's pixels: the intrinsics at its size (a frame
        # pair at another size than the configured camera's, e.g. a scaled-down stream).
        h, w = rgb.shape[:2]
        cue_intr = intr if (intr.width, intr.height) == (w, h) else scaled(intr, w, h)
        pred = row_prediction(net, rgb, cue_intr, self.config.cnn)
        probs = np.asarray(pred.probabilities, np.float64).reshape(-1)
        if probs.shape != (len(LABELS),) or not np.all(np.isfinite(probs)):
            return Command.stop(f"{why}; classifier output invalid: {probs.tolist()}")
        best = int(np.argmax(probs))
        conf = float(probs[best])
        ptuple = tuple(float(p) for p in probs)
        label = LABELS[best]
        who = "cue" if alone else "cnn"
        cnn = self.config.cnn
        bearing = pred.bearing_rad
        proportional = cnn.controller == "proportional" and bearing is not None
        if bearing is not None and proportional and not math.isfinite(bearing):
            cmd = Command.stop(f"{why}; classifier bearing invalid: {bearing}")
            return _with(cmd, probabilities=ptuple)
        gate = row_gate(ptuple, cnn, proportional)
        if not gate.passed:
            if gate.kind == "top":
                said = f"{who} {label} {conf:.2f} below {gate.threshold:.2f}"
            else:
                said = f"{who} {label} {conf:.2f}, row {gate.value:.2f} below {gate.threshold:.2f}"
            held = self.backup.hold(cnn) if proportional else None
            if held is None:
                return _with(Command.stop(f"{why}; {said}"), probabilities=ptuple)
            # A row followed a moment ago does not vanish in one frame (the row end coming
            # into view, a patch of glare): straight on along the carried heading for a while.
            age = self.backup.held_s() or 0.0
            deg = math.degrees(-held.heading_rad)
            reason = (
                f"{why}; {said}: holding the carried row bearing {deg:+.1f} deg "
                f"({age:.1f} of {cnn.hold_s:.1f} s)"
            )
            return Command(
                cnn.bearing_linear_m_s,
                held.angular_rad_s,
                Source.CNN,
                reason,
                probabilities=ptuple,
            )
        if proportional:
            assert bearing is not None
            # REP 103: the row runs left of the axis (bearing > 0) -> turn left (angular > 0);
            # the bearing is blended with the heading carried on the commands, and the depth
            # layer's last lane offset steers too while it is fresh (vinenav.core.backup).
            steer = self.backup.steer(bearing, cnn)
            deg = math.degrees(-steer.heading_rad)
            reason = f"{why}; {who} {label} {conf:.2f}, row bearing {deg:+.1f} deg"
            if steer.lateral_m is not None:
                reason += f", lane offset {steer.lateral_m:+.2f} m x {steer.lateral_weight:.2f}"
            return Command(
                cnn.bearing_linear_m_s,
                steer.angular_rad_s,
                Source.CNN,
                reason,
                probabilities=ptuple,
            )
        lin, ang = class_command(label, cnn)
        reason = f"{why}; {who} {label} {conf:.2f}"
        return Command(lin, ang, Source.CNN, reason, probabilities=ptuple)

    def _predict(self, rgb: np.ndarray) -> Prediction:
        """The classifier's :class:`Prediction` (``infer`` where it has one: the heading)."""
        clf = self.classifier
        assert clf is not None
        if clf is not self._typed_classifier:
            # A runtime Protocol check costs ~10 us: once per classifier, not per frame.
            self._typed_classifier = clf
            self._has_infer = isinstance(clf, HeadingClassifier)
        if self._has_infer:
            return cast(HeadingClassifier, clf).infer(rgb)
        return Prediction.of(np.asarray(clf.predict(rgb), dtype=np.float64))


def bounded(cmd: Command, control: ControlConfig) -> Command:
    """``cmd`` clamped to the control limits: 0 <= linear <= ``max_linear_m_s``, |angular| <=
    ``max_angular_rad_s``. The last thing every command passes, so no layer and no setting can
    command more (a clamp that changed something more than rounding says so in the reason)."""
    lin, ang, reason = _clamped(cmd.linear_m_s, cmd.angular_rad_s, cmd.reason, control)
    if lin == cmd.linear_m_s and ang == cmd.angular_rad_s:
        return cmd
    return replace(cmd, linear_m_s=lin, angular_rad_s=ang, reason=reason)


def _clamped(
    linear: float, angular: float, reason: str, control: ControlConfig
) -> tuple[float, float, str]:
    """(linear, angular, reason) within the control limits (see :func:`bounded`)."""
    lin = min(max(linear, 0.0), control.max_linear_m_s)
    limit = control.max_angular_rad_s
    ang = min(max(angular, -limit), limit)
    if lin == linear and ang == angular:
        return lin, ang, reason
    moved = max(abs(lin - linear), abs(ang - angular))
    if moved > 1e-9:
        log.warning("command (%r, %r) clamped to the control limits", linear, angular)
        reason = f"{reason}; clamped to the control limits"
    return lin, ang, reason


def _check_finite(linear: float, angular: float) -> None:
    if not (math.isfinite(linear) and math.isfinite(angular)):
        raise ValueError("non-finite command")


def _with(cmd: Command, **changes: object) -> Command:
    out = replace(cmd, **changes)  # type: ignore[arg-type]
    _check_finite(out.linear_m_s, out.angular_rad_s)
    return out


@lru_cache(maxsize=8)
def _frame_fx(intr: Intrinsics, width_px: int, height_px: int) -> float:
    """The focal length of ``intr`` scaled to a frame's size (cached: it depends on the
    intrinsics and the size only)."""
    return scaled(intr, width_px, height_px).fx


def window_record(file: str, cmd: Command) -> dict[str, Any]:
    """What ``vinenav window --json`` prints of one still: the file, the window, d and the
    command (the benchmarks score the same records)."""
    return {
        "file": file,
        "window": None if cmd.window is None else cmd.window.as_dict(),
        "d_px": cmd.d_px,
        "command": cmd.as_dict(),
        **telemetry_record(cmd),
    }


def telemetry_record(cmd: Command) -> dict[str, Any]:
    """The row-end state, lane offset and heading error of a command, JSON-ready (the
    window records and the ROS state carry the same fields)."""
    return {
        "row_end": None if cmd.row_end is None else cmd.row_end.as_dict(),
        "lateral_m": _rounded(cmd.lateral_m),
        "heading_rad": _rounded(cmd.heading_rad),
    }


def _rounded(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else round(x, 4)
