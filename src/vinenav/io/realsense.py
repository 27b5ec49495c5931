"""Intel RealSense frames through pyrealsense2: a live camera, a recording, and recording
synthetic frames without a camera (software device + recorder).

Live and playback both align depth to colour (as the paper's node did) and give depth in
millimetres whatever the camera's depth units. The RealSense SDK 2.5x records rosbag2
sqlite files (``.db3``), which :mod:`vinenav.io.bags` can also read without the SDK.
"""

from __future__ import annotations

import contextlib
import queue
import threading
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.core.camera import Intrinsics
from vinenav.core.types import Command
from vinenav.errors import DeviceError, FrameError
from vinenav.io.align import Pinhole, align_depth_to_color
from vinenav.io.pairing import Pairer, Stream
from vinenav.io.sources import Frame

#: No camera, a bad recording, or the SDK refused: the device error, under its old name.


def _rs() -> Any:
    try:
        import pyrealsense2 as rs
    except ImportError as exc:  # pragma: no cover - the realsense extra is not installed
        raise DeviceError("pyrealsense2 is not installed (pip install -e '.[realsense]')") from exc
    return rs


def _needs_align(profile: Any) -> bool:
    """False when depth and colour share intrinsics and the extrinsics are the identity."""
    rs = _rs()
    depth = profile.get_stream(rs.stream.depth).as_video_stream_profile()
    color = profile.get_stream(rs.stream.color).as_video_stream_profile()
    di, ci = depth.get_intrinsics(), color.get_intrinsics()
    same = (di.width, di.height, di.fx, di.fy, di.ppx, di.ppy) == (
        ci.width,
        ci.height,
        ci.fx,
        ci.fy,
        ci.ppx,
        ci.ppy,
    )
    try:
        ext = depth.get_extrinsics_to(color)
    except RuntimeError:
        return True
    identity = np.allclose(ext.rotation, np.eye(3).ravel()) and np.allclose(ext.translation, 0.0)
    return not (same and identity)


class _PipelineSource:
    """Shared part of live and playback: a started pipeline, aligned, in millimetres."""

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = timeout_s
        self.pipeline: Any = None
        self.align: Any = None
        self.depth_unit_mm = 1.0
        self.frames_read = 0
        #: The depth frames' intrinsics as the SDK gives them (colour's once aligned).
        self.intrinsics: Intrinsics | None = None

    def _start(self, config: Any) -> Any:
        rs = _rs()
        self.pipeline = rs.pipeline()
        try:
            profile = self.pipeline.start(config)
        except RuntimeError as exc:
            raise DeviceError(f"cannot start the RealSense pipeline: {exc}") from exc
        sensor = profile.get_device().first_depth_sensor()
        self.depth_unit_mm = float(sensor.get_depth_scale()) * 1000.0
        # Aligning streams that already coincide only adds the SDK's rounding holes.
        self.align = rs.align(rs.stream.color) if _needs_align(profile) else None
        stream = rs.stream.depth if self.align is None else rs.stream.color
        self.intrinsics = _intrinsics(
            _pinhole(profile.get_stream(stream).as_video_stream_profile().get_intrinsics())
        )
        return profile

    def _frame(self, frames: Any) -> Frame:
        aligned = frames if self.align is None else self.align.process(frames)
        depth, color = aligned.get_depth_frame(), aligned.get_color_frame()
        stamp = float(frames.get_timestamp()) / 1000.0
        if not depth or not color:
            return Frame(stamp, None, None, error="frameset without both depth and colour")
        d = np.asanyarray(depth.get_data())
        if abs(self.depth_unit_mm - 1.0) > 1e-6:
            d = np.clip(np.rint(d.astype(np.float64) * self.depth_unit_mm), 0, 65535).astype(
                np.uint16
            )
        rgb = np.asanyarray(color.get_data())
        if color.get_profile().format() == _rs().format.bgr8:
            rgb = rgb[:, :, ::-1]
        self.frames_read += 1
        return Frame(
            stamp, np.array(d, np.uint16), np.ascontiguousarray(rgb), intrinsics=self.intrinsics
        )

    def feedback(self, command: Command) -> None:
        """A camera does not react to commands."""

    def close(self) -> None:
        if self.pipeline is not None:
            with contextlib.suppress(RuntimeError):  # already stopped
                self.pipeline.stop()
            self.pipeline = None


class RealSenseLive(_PipelineSource):
    """A connected camera: depth z16 and colour rgb8, ``width`` x ``height`` at ``fps``."""

    def __init__(
        self,
        width: int = 640,
        height: int = 480,
        fps: int = 30,
        serial: str | None = None,
        timeout_s: float = 1.0,
    ) -> None:
        super().__init__(timeout_s)
        rs = _rs()
        devices = rs.context().query_devices()
        if devices.size() == 0:
            raise DeviceError(
                "no RealSense camera found (is it plugged in, on USB 3, with permissions?); "
                "use '--source bag FILE' to play a recording"
            )
        config = rs.config()
        if serial:
            config.enable_device(serial)
        config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        config.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
        self._start(config)

    def __iter__(self) -> Iterator[Frame]:
        last = 0.0
        while self.pipeline is not None:
            ok, frames = self.pipeline.try_wait_for_frames(int(self.timeout_s * 1000))
            if not ok:  # a camera that stops: the caller stops the robot
                last += self.timeout_s  # on the camera's clock, where the stamps live
                yield Frame(
                    last,
                    None,
                    None,
                    error=f"no frames from the camera for {self.timeout_s:g} s",
                )
                continue
            frame = self._frame(frames)
            last = frame.stamp_s
            yield frame


class RealSensePlayback:
    """A RealSense recording, played sensor by sensor as fast as it is consumed.

    The SDK's pipeline drops the first framesets of a file played faster than real time,
    so frames are taken from each sensor (nothing is dropped), paired by the camera's
    timestamps, and depth is aligned to colour here (:mod:`vinenav.io.align`) when the two
    cameras differ.
    """

    def __init__(self, path: str | Path, timeout_s: float = 2.0) -> None:
        self.path = Path(path)
        self.timeout_s = timeout_s
        if not self.path.is_file():
            raise DeviceError(f"{self.path}: no such RealSense recording")
        rs = _rs()
        try:
            self.device = rs.context().load_device(str(self.path))
        except RuntimeError as exc:
            raise DeviceError(f"{self.path}: not a playable RealSense recording ({exc})") from exc
        self.playback = self.device.as_playback()
        self.playback.set_real_time(False)  # never drop frames on a slow machine
        self.sensors: list[Any] = []
        profiles: dict[str, Any] = {}
        for sensor in self.device.query_sensors():
            for prof in sensor.get_stream_profiles():
                if prof.stream_type() in (rs.stream.depth, rs.stream.color):
                    profiles[str(prof.stream_type()).split(".")[-1]] = (sensor, prof)
        if set(profiles) != {"depth", "color"}:
            raise DeviceError(
                f"{self.path}: recording has streams {sorted(profiles)}, needs depth and color"
            )
        dsensor, dprof = profiles["depth"]
        self.depth_unit_mm = float(dsensor.as_depth_sensor().get_depth_scale()) * 1000.0
        dv, cv = dprof.as_video_stream_profile(), profiles["color"][1].as_video_stream_profile()
        self.depth_cam, self.color_cam = (
            _pinhole(dv.get_intrinsics()),
            _pinhole(cv.get_intrinsics()),
        )
        self._streams = (dv, cv)
        self.rotation, self.translation = np.eye(3), np.zeros(3)
        self.aligned = not self.depth_cam.same_as(self.color_cam)
        self.fps = int(cv.fps()) or 30
        self._profiles = profiles
        self._queue: queue.Queue[tuple[Stream, float, np.ndarray, int]] = queue.Queue(maxsize=8)
        self._closing = threading.Event()
        # As the node would: a frame out of order is a stop with its reason, so the SDK and
        # the rosbags reader (vinenav.io.bags) give the same frames for the same file.
        self.pairer = Pairer(0.5 / self.fps, on_out_of_order="fault")

    def _read_extrinsics(self) -> None:
        # The SDK knows a recording's extrinsics only once its sensors are open.
        dv, cv = self._streams
        try:
            ext = dv.get_extrinsics_to(cv)
        except RuntimeError as exc:
            raise DeviceError(
                f"{self.path}: recording has no depth-to-colour extrinsics ({exc})"
            ) from exc
        # RealSense stores rotations column-major.
        self.rotation = np.asarray(ext.rotation, np.float64).reshape(3, 3).T
        self.translation = np.asarray(ext.translation, np.float64)
        self.aligned = not (
            self.depth_cam.same_as(self.color_cam)
            and np.allclose(self.rotation, np.eye(3))
            and np.allclose(self.translation, 0.0)
        )

    def _on_frame(self, frame: Any) -> None:
        rs = _rs()
        kind: Stream = "depth" if frame.get_profile().stream_type() == rs.stream.depth else "color"
        data = np.array(np.asanyarray(frame.get_data()))  # copy: the SDK reuses its buffer
        if kind == "color" and frame.get_profile().format() == rs.format.bgr8:
            data = np.ascontiguousarray(data[:, :, ::-1])
        item = (kind, float(frame.get_timestamp()) / 1000.0, data, int(frame.get_frame_number()))
        while not self._closing.is_set():
            try:
                self._queue.put(item, timeout=0.1)  # back-pressure: playback waits for us
                return
            except queue.Full:
                continue

    def _to_frame(self, stamp: float, depth: np.ndarray, rgb: np.ndarray) -> Frame:
        if abs(self.depth_unit_mm - 1.0) > 1e-6:
            depth = np.clip(
                np.rint(depth.astype(np.float64) * self.depth_unit_mm), 0, 65535
            ).astype(np.uint16)
        if self.aligned:
            depth = align_depth_to_color(
                depth, self.depth_cam, self.color_cam, self.rotation, self.translation
            )
        # The SDK's stream intrinsics: the colour camera's once depth is aligned to it.
        intr = _intrinsics(self.color_cam if self.aligned else self.depth_cam)
        return Frame(stamp, depth.astype(np.uint16), rgb, intrinsics=intr)

    def __iter__(self) -> Iterator[Frame]:
        rs = _rs()
        # Paused until every sensor listens: the first sensor started would otherwise play
        # frames of the others before they have a callback.
        self.playback.pause()
        for sensor, prof in self._profiles.values():
            sensor.open(prof)
            sensor.start(self._on_frame)
            self.sensors.append(sensor)
        self.playback.resume()
        self._read_extrinsics()
        idle_since = time.monotonic()
        try:
            while True:
                try:
                    kind, stamp, data, _ = self._queue.get(timeout=0.05)
                except queue.Empty:
                    stopped = self.playback.current_status() == rs.playback_status.stopped
                    if stopped or time.monotonic() - idle_since > self.timeout_s:
                        break
                    continue
                idle_since = time.monotonic()
                pair = self.pairer.push(kind, stamp, data)
                if pair is None:
                    continue
                if pair.depth is None or pair.rgb is None:
                    yield pair  # out of order: the reason travels to the planner
                else:
                    yield self._to_frame(pair.stamp_s, pair.depth, pair.rgb)
        finally:
            self.close()
        self.pairer.flush()

    def feedback(self, command: Command) -> None:
        """A recording does not react to commands."""

    def close(self) -> None:
        self._closing.set()
        for sensor in self.sensors:
            try:
                sensor.stop()
                sensor.close()
            except RuntimeError:
                pass  # already stopped at the end of the file
        self.sensors = []


def _pinhole(intr: Any) -> Pinhole:
    return Pinhole(
        int(intr.width),
        int(intr.height),
        float(intr.fx),
        float(intr.fy),
        float(intr.ppx),
        float(intr.ppy),
    )


def _intrinsics(cam: Pinhole) -> Intrinsics:
    return Intrinsics(
        width=cam.width, height=cam.height, fx=cam.fx, fy=cam.fy, cx=cam.cx, cy=cam.cy
    )


def record_synthetic(
    path: str | Path,
    frames: Iterable[tuple[np.ndarray, np.ndarray]],
    fps: int = 30,
    fx: float = 387.34,
    depth_unit_m: float = 0.001,
    compressed: bool = False,
    baseline_m: float = 0.0,
    *,
    overwrite: bool = False,
) -> int:
    """Record ``(depth counts uint16, rgb uint8)`` frames as a genuine RealSense recording.

    Uses the SDK's software device (a virtual camera with a depth and a colour sensor) and
    its recorder, so the file is exactly what ``rs-record`` would write. The SDK 2.5x insists
    on a ``.db3`` name. ``baseline_m`` puts the colour camera that far along +x of the depth
    camera (0: the streams are already aligned). Returns the number of frame pairs recorded.
    """
    rs = _rs()
    path = Path(path)
    if path.suffix != ".db3":
        raise DeviceError(f"{path}: the RealSense SDK records .db3 files")
    items = list(frames)
    if not items:
        raise DeviceError("no frames to record")
    h, w = items[0][0].shape
    from vinenav.io.outputs import claim_output

    claim_output(path, overwrite=overwrite)  # an existing recording is replaced only if asked
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.exists():
        path.unlink()  # the SDK's recorder writes the named file itself

    dev = rs.software_device()
    sensors, profiles = [], []
    for i, (name, stream, fmt, bpp) in enumerate(
        (
            ("Depth", rs.stream.depth, rs.format.z16, 2),
            ("Color", rs.stream.color, rs.format.rgb8, 3),
        )
    ):
        intr = rs.intrinsics()
        intr.width, intr.height, intr.fx, intr.fy = w, h, fx, fx
        intr.ppx, intr.ppy, intr.model, intr.coeffs = (
            w / 2.0,
            h / 2.0,
            rs.distortion.none,
            [0.0] * 5,
        )
        vs = rs.video_stream()
        vs.type, vs.index, vs.uid, vs.width, vs.height = stream, 0, i, w, h
        vs.fps, vs.bpp, vs.fmt, vs.intrinsics = fps, bpp, fmt, intr
        sensor = dev.add_sensor(name)
        profiles.append(sensor.add_video_stream(vs))
        sensors.append(sensor)
    sensors[0].add_read_only_option(rs.option.depth_units, depth_unit_m)
    ext = rs.extrinsics()
    ext.rotation, ext.translation = (
        [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        [baseline_m, 0.0, 0.0],
    )
    profiles[0].register_extrinsics_to(profiles[1], ext)

    recorder = rs.recorder(str(path), dev, compressed)
    received = [0]
    done = threading.Event()

    def on_frame(_frame: Any) -> None:
        received[0] += 1
        if received[0] >= 2 * len(items):
            done.set()

    for sensor, profile in zip(sensors, profiles, strict=True):
        sensor.open(profile)
        sensor.start(on_frame)
    for n, (depth, rgb) in enumerate(items):
        if (
            depth.shape != (h, w)
            or depth.dtype != np.uint16
            or rgb.shape != (h, w, 3)
            or rgb.dtype != np.uint8
        ):
            raise FrameError(f"frame {n}: depth must be {h}x{w} uint16 and colour {h}x{w}x3 uint8")
        for sensor, profile, arr, bpp in (
            (sensors[0], profiles[0], depth, 2),
            (sensors[1], profiles[1], rgb, 3),
        ):
            f = rs.software_video_frame()
            f.pixels = np.ascontiguousarray(arr)
            f.bpp, f.stride = bpp, w * bpp
            f.timestamp = n * 1000.0 / fps
            f.domain = rs.timestamp_domain.hardware_clock
            f.frame_number = n
            f.profile = profile.as_video_stream_profile()
            sensor.on_video_frame(f)
        # Paced like a camera: the recorder stores arrival times, and playback replays them.
        time.sleep(1.0 / fps)
    done.wait(timeout=5.0)
    for sensor in sensors:
        sensor.stop()
        sensor.close()
    del recorder  # the file is finalised when the recorder goes away
    return len(items)
