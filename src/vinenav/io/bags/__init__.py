"""Recorded bags (with ``rosbags``): RGB-D frames in, commands and recordings out.

* :mod:`~vinenav.io.bags.family`: the three families (ROS 1, rosbag2 sqlite3 and mcap),
  which one a path is, and the naming rule of outputs (the path given is the path written).
* :mod:`~vinenav.io.bags.reader`: :class:`BagFrames` (paired frames of a recording, damage
  counted rather than fatal) and :func:`read_commands_bag`.
* :mod:`~vinenav.io.bags.messages`: the messages vinenav writes (images, CameraInfo,
  TwistStamped).
* :mod:`~vinenav.io.bags.writer`: :class:`BagWriter`, :func:`write_commands_bag`,
  :class:`FrameRecorder` and :func:`write_frames_bag`; every bag is written under a
  temporary name and renamed into place (:mod:`vinenav.io.outputs`).

Commands are written as ``geometry_msgs/TwistStamped`` in the same family as the input.
"""

from vinenav.errors import BagError
from vinenav.io.bags.family import (
    CAMERA_INFO,
    CMD_TOPIC,
    COLOR_TOPIC,
    COMPRESSED,
    DEPTH_TOPIC,
    IMAGE,
    TWIST_STAMPED,
    BagFamily,
    bag_family,
    family_for_output,
    typestore,
)
from vinenav.io.bags.messages import (
    camera_info_message,
    compressed_message,
    image_message,
    twist_stamped,
)
from vinenav.io.bags.reader import BagFrames, BagInfo, info_topics_for, read_commands_bag
from vinenav.io.bags.writer import (
    BagWriter,
    FrameRecorder,
    commands_bag_path,
    write_commands_bag,
    write_frames_bag,
)

__all__ = [
    "CAMERA_INFO",
    "CMD_TOPIC",
    "COLOR_TOPIC",
    "COMPRESSED",
    "DEPTH_TOPIC",
    "IMAGE",
    "TWIST_STAMPED",
    "BagError",
    "BagFamily",
    "BagFrames",
    "BagInfo",
    "BagWriter",
    "FrameRecorder",
    "bag_family",
    "camera_info_message",
    "commands_bag_path",
    "compressed_message",
    "family_for_output",
    "image_message",
    "info_topics_for",
    "read_commands_bag",
    "twist_stamped",
    "typestore",
    "write_commands_bag",
    "write_frames_bag",
]
