"""Reading RGB-D frames and commands from recorded bags (with ``rosbags``).

Three families are read: ROS 1 ``.bag`` files, rosbag2 recordings (a directory with
``metadata.yaml``, sqlite3 or mcap) and raw rosbag2 storage files (``.db3``/``.mcap``),
which is what the RealSense SDK (2.5x) records. RealSense recordings use their own topic
names (``/device_0/sensor_0/Depth_0/image/data``...), so topics are found by message type
and encoding rather than by name; RealSense frames are stamped with the camera's own
timestamp from the ``image/metadata`` topic and scaled by the recorded depth units.

Damage never ends a replay early without a word: a message that cannot be deserialised comes
out as a frame with ``error`` set (so the planner stops with that reason) and is counted in
:attr:`BagFrames.skipped`; storage that fails part-way (a truncated or damaged file) ends
the frames there, with the reason in :attr:`BagFrames.note`.

With ``watchdog=(timeout_s, period_s)`` a replay also stops where the node's watchdog would
have: the node's timer is replayed on the recording's receive clock (each message's log
time, the node's arrival time), and when a camera stream or the pairs stop for longer than
the timeout, one stop frame with the watchdog's reason comes out at the first check after
it expired (stamped with that receive time), before the frames that follow the gap.
"""

from __future__ import annotations

import contextlib
import logging
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.core.camera import Intrinsics
from vinenav.core.types import Command
from vinenav.errors import BagError, ConfigError
from vinenav.io.bags.family import (
    CAMERA_INFO,
    CMD_TOPIC,
    COMPRESSED,
    IMAGE,
    BagFamily,
    bag_family,
    typestore,
)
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
from vinenav.ros.watchdog import Watchdog  # pure Python: the node's own watchdog, no ROS

logger = logging.getLogger(__name__)

#: How many messages of a topic are tried to learn its encoding before giving up on it.
_INSPECT_TRIES = 20

#: What to try when a bag cannot be opened at all, by family.
_RECOVERY = {
    BagFamily.ROS1: "if the recording was cut short, 'rosbag reindex' may recover it",
    BagFamily.SQLITE3: "if the file is damaged, sqlite3's '.recover' may rescue its rows",
    BagFamily.MCAP: "if the recording was cut short, 'mcap recover' may rebuild it",
}


def _norm(msgtype: str) -> str:
    return msgtype.replace("/msg/", "/")


def _cannot(path: Path, family: BagFamily, exc: Exception) -> BagError:
    return BagError(f"{path}: cannot read bag ({type(exc).__name__}: {exc}); {_RECOVERY[family]}")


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


def _first_readable(reader: Any, conn: Any) -> Any:
    """The first message of a connection that deserialises (None if none of the first few do)."""
    for tries, (c, _t, raw) in enumerate(reader.messages(connections=[conn])):
        if tries >= _INSPECT_TRIES:
            break
        try:
            return reader.deserialize(raw, c.msgtype)
        except Exception:  # noqa: BLE001, S112 - a damaged message: try the next one
            continue
    return None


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
    undecodable messages come out as frames with ``error`` set (see the module notes).
    """

    def __init__(
        self,
        path: str | Path,
        depth_topic: str | None = None,
        color_topic: str | None = None,
        tolerance_s: float = 0.02,
        watchdog: tuple[float, float] | None = None,
    ) -> None:
        self.path = Path(path)
        self.watchdog = watchdog
        self._watch: Watchdog | None = None
        self._tick_k = 0
        self._arrived = 0.0  # receive time of the message being handled
        self.family = bag_family(self.path)
        self._salvage_note = ""
        self.tolerance_s = tolerance_s
        self.pairer = Pairer(tolerance_s, on_out_of_order="fault")
        self.info = self._inspect(depth_topic, color_topic)
        #: Messages left out of the last iteration, by reason (each also came out as a stop).
        self.skipped: Counter[str] = Counter()
        #: Why the last iteration ended before the end of the bag ("" if it did not).
        self.note = ""

    @contextlib.contextmanager
    def _reader(self) -> Iterator[Any]:
        """The open bag (rosbags' AnyReader), or what an mcap cut short still holds."""
        from rosbags.highlevel import AnyReader

        try:
            reader = AnyReader([self.path], default_typestore=typestore(self.family))
            reader.open()
        except Exception as exc:  # noqa: BLE001 - rosbags raises several unrelated types
            salvage = self._salvage(exc)
            if salvage is None:
                raise _cannot(self.path, self.family, exc) from exc
            yield salvage
            return
        try:
            yield reader
        finally:
            reader.close()

    def _salvage(self, exc: Exception) -> Any:
        """An mcap cut short: its complete chunks, as a reader (None if nothing is left)."""
        if self.family is not BagFamily.MCAP:
            return None
        from vinenav.io.bags.salvage import McapSalvage

        files = [self.path] if self.path.is_file() else sorted(self.path.glob("*.mcap"))
        try:
            salvage = McapSalvage(files[0], typestore(self.family))
        except Exception:  # noqa: BLE001 - then it cannot be salvaged either
            return None
        if not salvage.message_count:
            return None
        self._salvage_note = (
            f"{self.path}: cut short ({exc}); replayed the {salvage.message_count} messages "
            f"of its {salvage.chunks} complete chunk(s); the rest is lost"
        )
        return salvage

    def _inspect(self, depth_topic: str | None, color_topic: str | None) -> BagInfo:
        image_topics: dict[str, str] = {}
        depth_unit_mm = 1.0
        try:
            with self._reader() as reader:
                conns = {c.topic: c for c in reader.connections}
                for topic, conn in sorted(conns.items()):
                    if _norm(conn.msgtype) not in (IMAGE, COMPRESSED):
                        continue
                    msg = _first_readable(reader, conn)
                    if msg is not None:
                        image_topics[topic] = str(getattr(msg, "encoding", None) or msg.format)
                infos: dict[str, Intrinsics | str] = {}
                for topic, conn in sorted(conns.items()):
                    if _norm(conn.msgtype) != CAMERA_INFO:
                        continue
                    msg = _first_readable(reader, conn)
                    if msg is None:
                        continue
                    try:
                        infos[topic] = intrinsics_from_message(msg)
                    except ConfigError as exc:
                        infos[topic] = str(exc)
                units = next((t for t in conns if t.endswith("/option/Depth_Units/value")), None)
                if units is not None:
                    msg = _first_readable(reader, conns[units])
                    if msg is not None:
                        depth_unit_mm = float(msg.data) * 1000.0
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise _cannot(self.path, self.family, exc) from exc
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
            logger.info(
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
        logger.warning(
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
        self.skipped = Counter()
        with self._reader() as reader:
            self.note = self._salvage_note
            if self.note:
                logger.warning("%s", self.note)
            conns = [c for c in reader.connections if c.topic in kinds or c.topic in meta_topics]
            messages = reader.messages(connections=conns)
            self._watch = None
            while True:
                try:
                    conn, t_ns, raw = next(messages)
                except StopIteration:
                    break
                except Exception as exc:  # noqa: BLE001 - the storage itself failed part-way
                    self.note = (
                        f"{self.path}: reading stopped early ({type(exc).__name__}: {exc}); "
                        f"the frames before it were replayed; {_RECOVERY[self.family]}"
                    )
                    logger.warning("%s", self.note)
                    break
                yield from self._watchdog_until(t_ns * 1e-9)
                what = "metadata" if conn.topic in meta_topics else kinds[conn.topic]
                try:
                    msg = reader.deserialize(raw, conn.msgtype)
                except Exception as exc:  # noqa: BLE001 - rosbags raises several unrelated types
                    reason = f"{what} message on {conn.topic} cannot be deserialised"
                    self.skipped[reason] += 1
                    logger.debug("%s: %s: %s", self.path, reason, exc)
                    if what != "metadata":  # a lost frame: the planner stops, as on the robot
                        yield Frame(t_ns * 1e-9, None, None, error=reason)
                    continue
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
                self._arrived = t_ns * 1e-9
                if info.realsense:
                    if kind in pending:  # no metadata came for the previous one
                        yield from self._push(kind, *pending.pop(kind))
                    pending[kind] = (stamp, arr)
                else:
                    yield from self._push(kind, stamp, arr)
            for kind, (stamp, arr) in list(pending.items()):
                yield from self._push(kind, stamp, arr)
        self.pairer.flush()

    def _push(self, kind: Stream, stamp: float, arr: np.ndarray) -> Iterator[Frame]:
        if not np.isfinite(stamp):
            yield Frame(0.0, None, None, error=f"{kind} frame without a timestamp")
            return
        frame = self.pairer.push(kind, stamp, arr)
        if self._watch is not None and (frame is None or not frame.error):
            self._watch.feed(kind, self._arrived)  # as the node: a frame in order arrived
            if frame is not None:
                self._watch.paired(self._arrived)
                self._watch.expired = False
        if frame is not None:
            intr = self.info.intrinsics
            yield frame if intr is None or frame.error else replace(frame, intrinsics=intr)

    def _watchdog_until(self, now_s: float) -> Iterator[Frame]:
        """The node's watchdog checks up to ``now_s`` (receive clock): a stop frame at the
        first check that finds the frames too old, once per outage."""
        if self.watchdog is None:
            return
        timeout_s, period_s = self.watchdog
        wd = self._watch
        if wd is None:  # the first message starts the node's clock
            self._watch = Watchdog(timeout_s, started_s=now_s)
            self._tick_k = 1
            return
        start = wd.started_s
        if not wd.expired:
            seen = [s if s is not None else start for s in (wd.depth_s, wd.color_s, wd.pair_s)]
            due = min(seen) + timeout_s  # the checks find nothing before this
            # the checks (at start + k * period) from just before it up to now; rounding may
            # put the first one a hair early, so each is asked (two or three at most)
            k = max(self._tick_k, int((due - start) // period_s))
            while (tick := start + k * period_s) <= now_s:
                k += 1
                reason = wd.check(tick)
                if reason is not None:
                    yield Frame(tick, None, None, error=reason)
                    break
        # the checks up to now are done
        self._tick_k = max(self._tick_k, int((now_s - start) // period_s) + 1)

    def feedback(self, command: Command) -> None:
        """A recording does not react to commands."""

    def close(self) -> None:
        """Nothing stays open between iterations."""


def read_commands_bag(path: str | Path, topic: str = CMD_TOPIC) -> list[tuple[float, float, float]]:
    """``(stamp_s, linear.x, angular.z)`` of every TwistStamped on ``topic``."""
    from rosbags.highlevel import AnyReader

    path = Path(path)
    family = bag_family(path)
    out: list[tuple[float, float, float]] = []
    with AnyReader([path], default_typestore=typestore(family)) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            raise BagError(f"{path}: no topic {topic}")
        for conn, t_ns, raw in reader.messages(connections=conns):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            out.append((_stamp_s(msg, t_ns), float(msg.twist.linear.x), float(msg.twist.angular.z)))
    return out
