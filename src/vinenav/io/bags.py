"""Reading RGB-D frames from, and writing commands to, recorded bags (with ``rosbags``).

Three families are read: ROS 1 ``.bag`` files, rosbag2 recordings (a directory with
``metadata.yaml``, sqlite3 or mcap) and raw rosbag2 storage files (``.db3``/``.mcap``),
which is what the RealSense SDK (2.5x) records. RealSense recordings use their own topic
names (``/device_0/sensor_0/Depth_0/image/data``...), so topics are found by message type
and encoding rather than by name; RealSense frames are stamped with the camera's own
timestamp from the ``image/metadata`` topic and scaled by the recorded depth units.

Commands are written as ``geometry_msgs/TwistStamped`` in the same family as the input.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vinenav.core.camera import Intrinsics, scaled
from vinenav.core.types import Command
from vinenav.errors import BagError, ConfigError
from vinenav.io.camera_info import intrinsics_from_message
from vinenav.io.images import (
    ImageError,
    depth_from_compressed,
    depth_from_image,
    is_color_encoding,
    is_depth_encoding,
    rgb_from_compressed,
    rgb_from_image,
)
from vinenav.io.pairing import Pairer, Stream
from vinenav.io.sources import Frame

log = logging.getLogger(__name__)

IMAGE = "sensor_msgs/Image"
COMPRESSED = "sensor_msgs/CompressedImage"
CAMERA_INFO = "sensor_msgs/CameraInfo"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
CMD_TOPIC = "/cmd_vel"


class BagFamily(StrEnum):
    ROS1 = "ros1"
    SQLITE3 = "sqlite3"
    MCAP = "mcap"

    def __str__(self) -> str:
        return self.value


def bag_family(path: str | Path) -> BagFamily:
    """Which family a recording belongs to, from its path (errors name the path)."""
    p = Path(path)
    if not p.exists():
        raise BagError(f"{p}: no such bag")
    if p.is_dir():
        meta = p / "metadata.yaml"
        if not meta.exists():
            raise BagError(f"{p}: a directory but not a rosbag2 recording (no metadata.yaml)")
        text = meta.read_text(encoding="utf-8", errors="replace")
        if "storage_identifier: mcap" in text or any(p.glob("*.mcap")):
            return BagFamily.MCAP
        return BagFamily.SQLITE3
    suffix = p.suffix.lower()
    if suffix == ".bag":
        return BagFamily.ROS1
    if suffix == ".db3":
        return BagFamily.SQLITE3
    if suffix == ".mcap":
        return BagFamily.MCAP
    raise BagError(f"{p}: not a bag (expected a .bag, .db3 or .mcap file or a rosbag2 directory)")


def _typestore(family: BagFamily) -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if family is BagFamily.ROS1 else Stores.ROS2_JAZZY)


def _norm(msgtype: str) -> str:
    return msgtype.replace("/msg/", "/")


@dataclass(frozen=True)
class BagInfo:
    """What was found in a recording."""

    path: Path
    family: BagFamily
    depth_topic: str
    color_topic: str
    realsense: bool
    depth_unit_mm: float = 1.0
    image_topics: dict[str, str] = field(default_factory=dict)  # topic -> encoding / format
    #: The depth image's intrinsics from its CameraInfo topic, and that topic (None: none).
    intrinsics: Intrinsics | None = None
    info_topic: str | None = None


def _stamp_s(msg: Any, fallback_ns: int) -> float:
    stamp = getattr(getattr(msg, "header", None), "stamp", None)
    if stamp is None:
        return fallback_ns * 1e-9
    sec = getattr(stamp, "sec", None)
    if sec is None:  # ROS 1 time
        sec, nsec = stamp.secs if hasattr(stamp, "secs") else 0, getattr(stamp, "nsecs", 0)
    else:
        nsec = stamp.nanosec
    value = float(sec) + float(nsec) * 1e-9
    return value if value > 0 else fallback_ns * 1e-9


def _metadata_topic(image_topic: str) -> str:
    # /device_0/sensor_0/Depth_0/image/data[/compressedDepth] -> .../Depth_0/image/metadata
    head = image_topic.split("/image/data")[0]
    return f"{head}/image/metadata"


def info_topics_for(image_topic: str) -> tuple[str, ...]:
    """The CameraInfo topics that may sit beside an image topic, the usual one first:
    ``/ns/image_raw`` -> ``/ns/camera_info`` (camera drivers); a RealSense recording's
    ``/device_0/sensor_0/Depth_0/image/data`` -> ``.../Depth_0/image/camera_info`` (SDK 2.5x)
    or ``.../Depth_0/info/camera_info`` (older SDKs)."""
    if "/image/data" in image_topic:
        head = image_topic.split("/image/data")[0]
        return f"{head}/image/camera_info", f"{head}/info/camera_info"
    topic = image_topic
    if topic.endswith(("/compressed", "/compressedDepth")):  # image_transport's suffix
        topic = topic.rsplit("/", 1)[0]
    return (f"{topic.rsplit('/', 1)[0]}/camera_info",)


def _parse_kv(text: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in text.split(";"):
        key, sep, value = item.partition("=")
        if sep:
            out[key.strip()] = value.strip()
    return out


class BagFrames:
    """Paired depth + colour frames of a recording, in time order.

    ``depth_topic``/``color_topic`` override the auto-detection. Iterating opens the bag;
    undecodable messages come out as frames with ``error`` set.
    """

    def __init__(
        self,
        path: str | Path,
        depth_topic: str | None = None,
        color_topic: str | None = None,
        tolerance_s: float = 0.02,
    ) -> None:
        self.path = Path(path)
        self.family = bag_family(self.path)
        self.tolerance_s = tolerance_s
        self.pairer = Pairer(tolerance_s, on_out_of_order="fault")
        self.info = self._inspect(depth_topic, color_topic)

    def _reader(self) -> Any:
        from rosbags.highlevel import AnyReader

        try:
            return AnyReader([self.path], default_typestore=_typestore(self.family))
        except Exception as exc:  # noqa: BLE001 - rosbags raises several unrelated types
            raise BagError(f"{self.path}: cannot open bag ({exc})") from exc

    def _inspect(self, depth_topic: str | None, color_topic: str | None) -> BagInfo:
        image_topics: dict[str, str] = {}
        depth_unit_mm = 1.0
        try:
            with self._reader() as reader:
                conns = {c.topic: c for c in reader.connections}
                for topic, conn in sorted(conns.items()):
                    if _norm(conn.msgtype) not in (IMAGE, COMPRESSED):
                        continue
                    for c, _t, raw in reader.messages(connections=[conn]):
                        msg = reader.deserialize(raw, c.msgtype)
                        image_topics[topic] = str(getattr(msg, "encoding", None) or msg.format)
                        break
                infos: dict[str, Intrinsics | str] = {}
                for topic, conn in sorted(conns.items()):
                    if _norm(conn.msgtype) != CAMERA_INFO:
                        continue
                    for c, _t, raw in reader.messages(connections=[conn]):
                        try:
                            infos[topic] = intrinsics_from_message(
                                reader.deserialize(raw, c.msgtype)
                            )
                        except ConfigError as exc:
                            infos[topic] = str(exc)
                        break
                units = next((t for t in conns if t.endswith("/option/Depth_Units/value")), None)
                if units is not None:
                    for c, _t, raw in reader.messages(connections=[conns[units]]):
                        depth_unit_mm = float(reader.deserialize(raw, c.msgtype).data) * 1000.0
                        break
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise BagError(f"{self.path}: cannot read bag ({type(exc).__name__}: {exc})") from exc
        realsense = any(t.startswith("/device_") for t in image_topics)
        listing = ", ".join(f"{t} [{e}]" for t, e in image_topics.items()) or "none"

        def is_depth(topic: str) -> bool:
            enc = image_topics[topic]
            return is_depth_encoding(enc) or "compresseddepth" in enc.lower()

        def is_color(topic: str) -> bool:
            enc = image_topics[topic]
            if "compresseddepth" in enc.lower():
                return False
            return is_color_encoding(enc) or any(k in enc.lower() for k in ("jpeg", "jpg", "png"))

        def pick(given: str | None, ok: Any, prefer: Sequence[str], what: str) -> str:
            if given is not None:
                if given not in image_topics:
                    raise BagError(
                        f"{self.path}: no image topic {given!r} (image topics: {listing})"
                    )
                if not ok(given):
                    raise BagError(
                        f"{self.path}: topic {given!r} is not a {what} image "
                        f"[{image_topics[given]}]"
                    )
                return given
            found = [t for t in image_topics if ok(t)]
            if not found:
                raise BagError(
                    f"{self.path}: no {what} image topic found (image topics: {listing})"
                )
            for key in prefer:
                preferred = [t for t in found if key in t.lower()]
                if preferred:
                    return preferred[0]
            return found[0]

        depth = pick(depth_topic, is_depth, ("aligned", "depth"), "depth")
        intrinsics, info_topic = self._depth_intrinsics(depth, infos)
        return BagInfo(
            path=self.path,
            family=self.family,
            depth_topic=depth,
            color_topic=pick(color_topic, is_color, ("color", "colour", "rgb"), "colour"),
            realsense=realsense,
            depth_unit_mm=depth_unit_mm if realsense else 1.0,
            image_topics=image_topics,
            intrinsics=intrinsics,
            info_topic=info_topic,
        )

    def _depth_intrinsics(
        self, depth_topic: str, infos: dict[str, Intrinsics | str]
    ) -> tuple[Intrinsics | None, str | None]:
        """The depth topic's CameraInfo (the one beside it), logged either way."""
        candidates = info_topics_for(depth_topic)
        topic = next((t for t in candidates if t in infos), candidates[0])
        found = infos.get(topic)
        if isinstance(found, Intrinsics):
            log.info(
                "%s: depth intrinsics from %s: fx %.2f fy %.2f cx %.2f cy %.2f at %dx%d",
                self.path,
                topic,
                found.fx,
                found.fy,
                found.cx,
                found.cy,
                found.width,
                found.height,
            )
            return found, topic
        why = f"{topic}: {found}" if isinstance(found, str) else f"no {topic} topic"
        log.warning(
            "%s: %s; the planner uses the configured intrinsics (camera.aligned: camera.color, "
            "else camera.depth)",
            self.path,
            why,
        )
        return None, None

    def _decode(self, kind: str, msg: Any) -> np.ndarray:
        unit = self.info.depth_unit_mm
        if kind == "depth":
            # The planner applies the camera's range; here only the units are known.
            return (
                depth_from_compressed(msg, depth_unit_mm=unit)
                if hasattr(msg, "format")
                else depth_from_image(msg, depth_unit_mm=unit)
            )
        return rgb_from_compressed(msg) if hasattr(msg, "format") else rgb_from_image(msg)

    def __iter__(self) -> Iterator[Frame]:
        info = self.info
        kinds: dict[str, Stream] = {info.depth_topic: "depth", info.color_topic: "color"}
        meta_topics = {_metadata_topic(t): t for t in kinds} if info.realsense else {}
        pending: dict[Stream, tuple[float, np.ndarray]] = {}
        # A replay must stop where the node stopped on the same messages: out of order is a fault.
        self.pairer = Pairer(self.tolerance_s, on_out_of_order="fault")
        try:
            with self._reader() as reader:
                conns = [
                    c for c in reader.connections if c.topic in kinds or c.topic in meta_topics
                ]
                for conn, t_ns, raw in reader.messages(connections=conns):
                    msg = reader.deserialize(raw, conn.msgtype)
                    if conn.topic in meta_topics:
                        # RealSense: the camera's timestamp (ms) follows each frame.
                        kind = kinds[meta_topics[conn.topic]]
                        if kind in pending:
                            _, arr = pending.pop(kind)
                            stamp = float(_parse_kv(str(msg.data)).get("timestamp", "nan")) / 1000.0
                            yield from self._push(kind, stamp, arr)
                        continue
                    kind = kinds[conn.topic]
                    stamp = _stamp_s(msg, t_ns)
                    try:
                        arr = self._decode(kind, msg)
                    except ImageError as exc:
                        # the codec's reason alone (it names the stream), as the nodes give it
                        yield Frame(stamp, None, None, error=str(exc))
                        continue
                    if info.realsense:
                        if kind in pending:  # no metadata came for the previous one
                            yield from self._push(kind, *pending.pop(kind))
                        pending[kind] = (stamp, arr)
                    else:
                        yield from self._push(kind, stamp, arr)
                for kind, (stamp, arr) in list(pending.items()):
                    yield from self._push(kind, stamp, arr)
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise BagError(f"{self.path}: cannot read bag ({type(exc).__name__}: {exc})") from exc
        self.pairer.flush()

    def _push(self, kind: Stream, stamp: float, arr: np.ndarray) -> Iterator[Frame]:
        if not np.isfinite(stamp):
            yield Frame(0.0, None, None, error=f"{kind} frame without a timestamp")
            return
        frame = self.pairer.push(kind, stamp, arr)
        if frame is not None:
            intr = self.info.intrinsics
            yield frame if intr is None or frame.error else replace(frame, intrinsics=intr)

    def feedback(self, command: Command) -> None:
        """A recording does not react to commands."""

    def close(self) -> None:
        """Nothing stays open between iterations."""


# --------------------------------------------------------------------------- writing


def _header(ts: Any, family: BagFamily, stamp_s: float, frame_id: str, seq: int) -> Any:
    sec = int(np.floor(stamp_s))
    nsec = int(round((stamp_s - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    time = ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
    header_cls = ts.types["std_msgs/msg/Header"]
    if family is BagFamily.ROS1:
        return header_cls(seq=seq, stamp=time, frame_id=frame_id)
    return header_cls(stamp=time, frame_id=frame_id)


class _Writer:
    """One rosbags writer of either family, with serialisation."""

    def __init__(self, path: Path, family: BagFamily) -> None:
        self.path, self.family = path, family
        self.ts = _typestore(family)
        if path.exists():
            shutil.rmtree(path) if path.is_dir() else path.unlink()
        path.parent.mkdir(parents=True, exist_ok=True)
        if family is BagFamily.ROS1:
            from rosbags.rosbag1 import Writer as Writer1

            self.writer: Any = Writer1(path)
        else:
            from rosbags.rosbag2 import StoragePlugin
            from rosbags.rosbag2 import Writer as Writer2

            plugin = StoragePlugin.MCAP if family is BagFamily.MCAP else StoragePlugin.SQLITE3
            self.writer = Writer2(path, version=9, storage_plugin=plugin)
        self.conns: dict[str, Any] = {}

    def __enter__(self) -> _Writer:
        self.writer.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.writer.close()

    def write(self, topic: str, msg: Any, stamp_s: float) -> None:
        msgtype = msg.__msgtype__
        if topic not in self.conns:
            self.conns[topic] = self.writer.add_connection(topic, msgtype, typestore=self.ts)
        if self.family is BagFamily.ROS1:
            data = self.ts.serialize_ros1(msg, msgtype)
        else:
            data = self.ts.serialize_cdr(msg, msgtype)
        self.writer.write(self.conns[topic], int(round(stamp_s * 1e9)), data)


def commands_bag_path(out_dir: str | Path, family: BagFamily) -> Path:
    """Where ``vinenav replay`` puts the commands bag: a .bag file or a rosbag2 directory."""
    return Path(out_dir) / ("commands.bag" if family is BagFamily.ROS1 else "commands")


def write_commands_bag(
    path: str | Path,
    family: BagFamily,
    records: Iterable[tuple[float, Command]],
    topic: str = CMD_TOPIC,
    frame_id: str = "base_link",
) -> int:
    """Write ``(stamp_s, command)`` as geometry_msgs/TwistStamped; returns the message count."""
    path = Path(path)
    n = 0
    try:
        with _Writer(path, family) as w:
            ts = w.ts
            vec = ts.types["geometry_msgs/msg/Vector3"]
            for stamp, cmd in records:
                twist = ts.types["geometry_msgs/msg/Twist"](
                    linear=vec(x=float(cmd.linear_m_s), y=0.0, z=0.0),
                    angular=vec(x=0.0, y=0.0, z=float(cmd.angular_rad_s)),
                )
                msg = ts.types[TWIST_STAMPED](
                    header=_header(ts, family, stamp, frame_id, n), twist=twist
                )
                w.write(topic, msg, stamp)
                n += 1
    except OSError as exc:
        raise BagError(f"{path}: cannot write bag ({exc})") from exc
    return n


def read_commands_bag(path: str | Path, topic: str = CMD_TOPIC) -> list[tuple[float, float, float]]:
    """``(stamp_s, linear.x, angular.z)`` of every TwistStamped on ``topic``."""
    from rosbags.highlevel import AnyReader

    path = Path(path)
    family = bag_family(path)
    out: list[tuple[float, float, float]] = []
    with AnyReader([path], default_typestore=_typestore(family)) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            raise BagError(f"{path}: no topic {topic}")
        for conn, t_ns, raw in reader.messages(connections=conns):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            out.append((_stamp_s(msg, t_ns), float(msg.twist.linear.x), float(msg.twist.angular.z)))
    return out


def image_message(
    ts: Any,
    family: BagFamily,
    array: np.ndarray,
    encoding: str,
    stamp_s: float,
    frame_id: str = "camera_color_optical_frame",
    seq: int = 0,
) -> Any:
    """A sensor_msgs/Image of an array (depth uint16/float32; colour uint8, ``encoding`` order)."""
    arr = np.ascontiguousarray(array)
    if arr.dtype.byteorder == ">":
        arr = arr.astype(arr.dtype.newbyteorder("<"))
    h, w = arr.shape[:2]
    channels = 1 if arr.ndim == 2 else arr.shape[2]
    step = w * channels * arr.dtype.itemsize
    return ts.types["sensor_msgs/msg/Image"](
        header=_header(ts, family, stamp_s, frame_id, seq),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=step,
        data=np.frombuffer(arr.tobytes(), np.uint8),
    )


def compressed_message(
    ts: Any, family: BagFamily, array: np.ndarray, depth: bool, stamp_s: float, seq: int = 0
) -> Any:
    """A sensor_msgs/CompressedImage as image_transport writes it (PNG; compressedDepth header)."""
    if depth:
        ok, png = cv2.imencode(".png", array)
        data = np.zeros(12, np.uint8).tobytes() + png.tobytes()
        fmt = "16UC1; compressedDepth png"
    else:
        ok, png = cv2.imencode(".png", np.ascontiguousarray(array[:, :, ::-1]))
        data = png.tobytes()
        fmt = "rgb8; png compressed bgr8"
    if not ok:  # pragma: no cover - OpenCV encodes any uint8/uint16 image
        raise BagError("PNG encoding failed")
    return ts.types["sensor_msgs/msg/CompressedImage"](
        header=_header(ts, family, stamp_s, "camera", seq),
        format=fmt,
        data=np.frombuffer(data, np.uint8),
    )


def camera_info_message(
    ts: Any, family: BagFamily, intr: Intrinsics, stamp_s: float, frame_id: str, seq: int = 0
) -> Any:
    """A sensor_msgs/CameraInfo of pinhole intrinsics (no distortion: plumb_bob, zeros)."""
    k = np.array([intr.fx, 0.0, intr.cx, 0.0, intr.fy, intr.cy, 0.0, 0.0, 1.0])
    p = np.array([intr.fx, 0.0, intr.cx, 0.0, 0.0, intr.fy, intr.cy, 0.0, 0.0, 0.0, 1.0, 0.0])
    roi = ts.types["sensor_msgs/msg/RegionOfInterest"](
        x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
    )
    values = {"d": np.zeros(5), "k": k, "r": np.eye(3).ravel(), "p": p}
    if family is BagFamily.ROS1:
        values = {name.upper(): value for name, value in values.items()}
    return ts.types["sensor_msgs/msg/CameraInfo"](
        header=_header(ts, family, stamp_s, frame_id, seq),
        height=intr.height,
        width=intr.width,
        distortion_model="plumb_bob",
        binning_x=0,
        binning_y=0,
        roi=roi,
        **values,
    )


DEPTH_TOPIC = "/camera/camera/aligned_depth_to_color/image_raw"
COLOR_TOPIC = "/camera/camera/color/image_raw"


def family_for_output(path: str | Path, fmt: str | None = None) -> BagFamily:
    """The family to record in: ``fmt`` if given, else ``.bag`` -> ROS 1, ``.mcap`` -> mcap,
    anything else a rosbag2 sqlite3 directory."""
    if fmt is not None:
        try:
            return BagFamily(fmt)
        except ValueError:
            known = ", ".join(f.value for f in BagFamily)
            raise BagError(f"bag format {fmt!r} is not one of {known}") from None
    suffix = Path(path).suffix.lower()
    return {".bag": BagFamily.ROS1, ".mcap": BagFamily.MCAP}.get(suffix, BagFamily.SQLITE3)


class FrameRecorder:
    """Records RGB-D frames as a bag as they come (a camera driver under ``ros2 bag record``)."""

    def __init__(
        self,
        path: str | Path,
        family: BagFamily,
        depth_topic: str = DEPTH_TOPIC,
        color_topic: str = COLOR_TOPIC,
        color_encoding: str = "rgb8",
        compressed: bool = False,
        depth_info: Intrinsics | None = None,
        color_info: Intrinsics | None = None,
    ) -> None:
        if color_encoding not in ("rgb8", "bgr8"):
            raise BagError(f"color_encoding {color_encoding!r} is not rgb8 or bgr8")
        #: CameraInfo written beside each image topic (scaled to the image's size), if given.
        self.infos = (depth_info, color_info)
        self.family = family
        self.topics = (depth_topic, color_topic)
        self.color_encoding, self.compressed = color_encoding, compressed
        self._w = _Writer(Path(path), family)
        self._w.__enter__()
        self.frames = 0

    def write(
        self,
        stamp: float,
        depth: np.ndarray,
        rgb: np.ndarray,
        depth_info: Intrinsics | None = None,
    ) -> None:
        """One frame pair; ``depth_info`` (the frame's own intrinsics) before the recorder's."""
        w, family, n = self._w, self.family, self.frames
        if self.compressed:
            dmsg = compressed_message(w.ts, family, depth, True, stamp, n)
            cmsg = compressed_message(w.ts, family, rgb, False, stamp, n)
        else:
            dmsg = image_message(w.ts, family, depth, "16UC1", stamp, seq=n)
            color = rgb if self.color_encoding == "rgb8" else rgb[:, :, ::-1]
            cmsg = image_message(w.ts, family, color, self.color_encoding, stamp, seq=n)
        w.write(self.topics[0], dmsg, stamp)
        w.write(self.topics[1], cmsg, stamp)
        infos = (depth_info or self.infos[0], self.infos[1])
        for topic, intr, image, frame_id in zip(
            self.topics,
            infos,
            (depth, rgb),
            ("camera_depth_optical_frame", "camera_color_optical_frame"),
            strict=True,
        ):
            if intr is not None:
                intr = scaled(intr, int(image.shape[1]), int(image.shape[0]))
                w.write(
                    info_topics_for(topic)[0],
                    camera_info_message(w.ts, family, intr, stamp, frame_id, n),
                    stamp,
                )
        self.frames += 1

    def close(self) -> None:
        self._w.__exit__(None, None, None)


def write_frames_bag(
    path: str | Path,
    family: BagFamily,
    frames: Iterable[tuple[float, np.ndarray, np.ndarray]],
    depth_topic: str = DEPTH_TOPIC,
    color_topic: str = COLOR_TOPIC,
    color_encoding: str = "rgb8",
    compressed: bool = False,
    depth_info: Intrinsics | None = None,
    color_info: Intrinsics | None = None,
) -> int:
    """Record ``(stamp_s, depth_mm, rgb)`` frames as a bag (with CameraInfo topics beside the
    images when ``depth_info`` / ``color_info`` are given); returns the frame count."""
    rec = FrameRecorder(
        path,
        family,
        depth_topic,
        color_topic,
        color_encoding,
        compressed,
        depth_info=depth_info,
        color_info=color_info,
    )
    try:
        for stamp, depth, rgb in frames:
            rec.write(stamp, depth, rgb)
    finally:
        rec.close()
    return rec.frames
