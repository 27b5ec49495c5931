"""Writing bags: commands as TwistStamped, RGB-D frames as a recording.

Every bag is written under a hidden temporary name beside its target and renamed into place
when closed (:mod:`vinenav.io.outputs`): an existing path is replaced only with
``overwrite=True``, and a failed write leaves what was there. The path given is the path
written (the naming rule in :mod:`vinenav.io.bags.family`).
"""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Iterable
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from vinenav.core.camera import Intrinsics, scaled
from vinenav.core.types import Command
from vinenav.errors import BagError
from vinenav.io.bags.family import (
    CMD_TOPIC,
    COLOR_TOPIC,
    DEPTH_TOPIC,
    FILE_SUFFIXES,
    BagFamily,
    typestore,
)
from vinenav.io.bags.messages import (
    camera_info_message,
    compressed_message,
    image_message,
    twist_stamped,
)
from vinenav.io.bags.reader import info_topics_for
from vinenav.io.outputs import PathLike, atomic_output, temporary_beside


class BagWriter:
    """One rosbags writer of any family, with serialisation; a context manager.

    ``path`` must not exist unless ``overwrite``; ``inputs`` are paths it may never be (the
    command's own inputs). The bag appears at ``path`` only when the writer closes."""

    def __init__(
        self,
        path: str | Path,
        family: BagFamily,
        *,
        overwrite: bool = False,
        inputs: Iterable[PathLike | None] = (),
    ) -> None:
        self.path, self.family = Path(path), family
        suffix_family = FILE_SUFFIXES.get(self.path.suffix.lower())
        if suffix_family is not None and suffix_family is not family:
            raise BagError(f"{self.path}: a {self.path.suffix} file is a {suffix_family} bag")
        if family is BagFamily.ROS1 and suffix_family is None:
            raise BagError(f"{self.path}: a ROS 1 bag is one file; name it NAME.bag")
        self.ts = typestore(family)
        self.conns: dict[str, Any] = {}
        self._stack = contextlib.ExitStack()
        self._stage: Path | None = None
        self._open = False
        try:
            self._temporary = self._stack.enter_context(
                atomic_output(self.path, overwrite=overwrite, inputs=inputs)
            )
            self.writer: Any = self._make_writer()
        except OSError as exc:
            self._stack.close()
            raise BagError(f"{self.path}: cannot write bag ({exc})") from exc
        except BaseException:
            self._stack.close()
            raise

    def _make_writer(self) -> Any:
        if self.family is BagFamily.ROS1:
            from rosbags.rosbag1 import Writer as Writer1

            return Writer1(self._temporary)
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as Writer2

        # rosbags names the storage file after its directory, so the directory is written
        # under its final name inside a hidden staging folder.
        self._stage = temporary_beside(self.path, "stage")
        self._stage.mkdir()
        name = self.path.stem if self.path.suffix.lower() in FILE_SUFFIXES else self.path.name
        self._bag_dir = self._stage / name
        plugin = StoragePlugin.MCAP if self.family is BagFamily.MCAP else StoragePlugin.SQLITE3
        return Writer2(self._bag_dir, version=9, storage_plugin=plugin)

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is None:
            self.close()
        else:
            self.abort(exc_type, exc, tb)

    def open(self) -> None:
        try:
            self.writer.open()
        except BaseException as exc:
            self.abort(type(exc), exc, exc.__traceback__)
            raise
        self._open = True

    def write(self, topic: str, msg: Any, stamp_s: float) -> None:
        msgtype = msg.__msgtype__
        if topic not in self.conns:
            self.conns[topic] = self.writer.add_connection(topic, msgtype, typestore=self.ts)
        if self.family is BagFamily.ROS1:
            data = self.ts.serialize_ros1(msg, msgtype)
        else:
            data = self.ts.serialize_cdr(msg, msgtype)
        self.writer.write(self.conns[topic], int(round(stamp_s * 1e9)), data)

    def close(self) -> None:
        """Finish the bag and put it at its path (replacing what was there, if allowed)."""
        if not self._open:
            return
        self._open = False
        try:
            self.writer.close()
            if self._stage is not None:
                # rosbags names the storage file NAME.mcap / NAME.db3 whatever the case given.
                storage = ".mcap" if self.family is BagFamily.MCAP else ".db3"
                inner = (
                    self._bag_dir / f"{self._bag_dir.name}{storage}"
                    if self.path.suffix.lower() in FILE_SUFFIXES
                    else self._bag_dir
                )
                inner.rename(self._temporary)
                shutil.rmtree(self._stage)
        except BaseException as exc:
            self._discard_stage()
            self._stack.__exit__(type(exc), exc, exc.__traceback__)
            raise
        self._stack.close()

    def abort(
        self,
        exc_type: type[BaseException] | None = None,
        exc: BaseException | None = None,
        tb: TracebackType | None = None,
    ) -> None:
        """Drop what was written; the path keeps what it held."""
        if self._open:
            self._open = False
            with contextlib.suppress(Exception):
                self.writer.close()
        self._discard_stage()
        failure = exc if exc is not None else BagError(f"{self.path}: writing abandoned")
        with contextlib.suppress(BaseException):
            self._stack.__exit__(type(failure), failure, tb)

    def _discard_stage(self) -> None:
        if self._stage is not None and self._stage.exists():
            shutil.rmtree(self._stage, ignore_errors=True)


def commands_bag_path(out_dir: str | Path, family: BagFamily) -> Path:
    """Where ``vinenav replay`` puts the commands bag: ``commands.bag`` (ROS 1) or a rosbag2
    directory ``commands/`` of the input's family."""
    return Path(out_dir) / ("commands.bag" if family is BagFamily.ROS1 else "commands")


def write_commands_bag(
    path: str | Path,
    family: BagFamily,
    records: Iterable[tuple[float, Command]],
    topic: str = CMD_TOPIC,
    frame_id: str = "base_link",
    *,
    overwrite: bool = False,
    inputs: Iterable[PathLike | None] = (),
) -> int:
    """Write ``(stamp_s, command)`` as geometry_msgs/TwistStamped; returns the message count."""
    path = Path(path)
    n = 0
    try:
        with BagWriter(path, family, overwrite=overwrite, inputs=inputs) as w:
            for stamp, cmd in records:
                w.write(topic, twist_stamped(w.ts, family, cmd, stamp, frame_id, n), stamp)
                n += 1
    except OSError as exc:
        raise BagError(f"{path}: cannot write bag ({exc})") from exc
    return n


class FrameRecorder:
    """Records RGB-D frames as a bag as they come (a camera driver under ``ros2 bag record``).

    The bag appears at ``path`` on :meth:`close` (also after an interrupted run: it then
    holds the frames so far); :meth:`abort` drops it."""

    def __init__(
        self,
        path: str | Path,
        family: BagFamily,
        depth_topic: str = DEPTH_TOPIC,
        color_topic: str = COLOR_TOPIC,
        color_encoding: str = "rgb8",
        compressed: bool = False,
        *,
        overwrite: bool = False,
        inputs: Iterable[PathLike | None] = (),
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
        self._w = BagWriter(Path(path), family, overwrite=overwrite, inputs=inputs)
        self._w.open()
        self.frames = 0

    @property
    def path(self) -> Path:
        return self._w.path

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
        self._w.close()

    def abort(self) -> None:
        self._w.abort()


def write_frames_bag(
    path: str | Path,
    family: BagFamily,
    frames: Iterable[tuple[float, np.ndarray, np.ndarray]],
    depth_topic: str = DEPTH_TOPIC,
    color_topic: str = COLOR_TOPIC,
    color_encoding: str = "rgb8",
    compressed: bool = False,
    *,
    overwrite: bool = False,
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
        overwrite=overwrite,
        depth_info=depth_info,
        color_info=color_info,
    )
    try:
        for stamp, depth, rgb in frames:
            rec.write(stamp, depth, rgb)
    except BaseException:
        rec.abort()
        raise
    rec.close()
    return rec.frames
