"""The three bag families, how a path says which one it is, and the topic names written.

Naming rule for outputs (``--record``, the commands bag, :func:`write_frames_bag`): the
path the user gives is the path written.

* ``NAME.bag``: a ROS 1 bag file.
* ``NAME.mcap``: one mcap storage file (rosbag2's mcap format, no ``metadata.yaml``; rosbags,
  ``ros2 bag`` and Foxglove read it as it is).
* ``NAME.db3``: one sqlite3 storage file (the format the RealSense SDK records).
* any other name: a rosbag2 directory ``NAME/`` holding ``metadata.yaml`` and
  ``NAME.db3`` (or ``NAME.mcap`` when the mcap family is asked for).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vinenav._compat import StrEnum
from vinenav.errors import BagError

IMAGE = "sensor_msgs/Image"
COMPRESSED = "sensor_msgs/CompressedImage"
CAMERA_INFO = "sensor_msgs/CameraInfo"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
CMD_TOPIC = "/cmd_vel"
DEPTH_TOPIC = "/camera/camera/aligned_depth_to_color/image_raw"
COLOR_TOPIC = "/camera/camera/color/image_raw"


class BagFamily(StrEnum):
    ROS1 = "ros1"
    SQLITE3 = "sqlite3"
    MCAP = "mcap"

    def __str__(self) -> str:
        return self.value


#: The suffixes that name one file of a family (any other path is a rosbag2 directory).
FILE_SUFFIXES = {".bag": BagFamily.ROS1, ".db3": BagFamily.SQLITE3, ".mcap": BagFamily.MCAP}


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
    family = FILE_SUFFIXES.get(p.suffix.lower())
    if family is None:
        raise BagError(
            f"{p}: not a bag (expected a .bag, .db3 or .mcap file or a rosbag2 directory)"
        )
    return family


def family_for_output(path: str | Path, fmt: str | None = None) -> BagFamily:
    """The family to write ``path`` in: its suffix (``.bag``, ``.mcap``, ``.db3``) decides; a
    path without one is a rosbag2 directory of ``fmt`` (default sqlite3)."""
    family: BagFamily | None = None
    if fmt is not None:
        try:
            family = BagFamily(fmt)
        except ValueError:
            known = ", ".join(f.value for f in BagFamily)
            raise BagError(f"bag format {fmt!r} is not one of {known}") from None
    by_suffix = FILE_SUFFIXES.get(Path(path).suffix.lower())
    if by_suffix is not None and family is not None and family is not by_suffix:
        raise BagError(f"{path}: a {Path(path).suffix} file is a {by_suffix} bag, not {family}")
    if family is BagFamily.ROS1 and by_suffix is None:
        raise BagError(f"{path}: a ROS 1 bag is one file; name it NAME.bag")
    return by_suffix or family or BagFamily.SQLITE3


def typestore(family: BagFamily) -> Any:
    """The rosbags type store of a family (ROS 1 Noetic or ROS 2 Jazzy messages)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if family is BagFamily.ROS1 else Stores.ROS2_JAZZY)
