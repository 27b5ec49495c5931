"""Frames in and commands out: bags, RealSense, image messages, frame sources and the
drive loop."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vinenav._lazy import attach

if TYPE_CHECKING:
    from vinenav.errors import BagError, DeviceError, ImageError
    from vinenav.io.bags import BagFrames, read_commands_bag, write_commands_bag, write_frames_bag
    from vinenav.io.commands import CommandLog, read_commands_csv
    from vinenav.io.drive import DriveStats, drive
    from vinenav.io.images import depth_from_image, rgb_from_image
    from vinenav.io.pairing import Pairer
    from vinenav.io.realsense import RealSenseLive, RealSensePlayback
    from vinenav.io.sources import Frame, FrameSource
    from vinenav.io.video import OverlayVideo

__all__ = [
    "BagError",
    "BagFrames",
    "CommandLog",
    "DeviceError",
    "DriveStats",
    "Frame",
    "FrameSource",
    "ImageError",
    "OverlayVideo",
    "Pairer",
    "RealSenseLive",
    "RealSensePlayback",
    "depth_from_image",
    "drive",
    "read_commands_bag",
    "read_commands_csv",
    "rgb_from_image",
    "write_commands_bag",
    "write_frames_bag",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        "Frame": "vinenav.io.sources",
        "FrameSource": "vinenav.io.sources",
        "Pairer": "vinenav.io.pairing",
        "DriveStats": "vinenav.io.drive",
        "drive": "vinenav.io.drive",
        "BagFrames": "vinenav.io.bags",
        "read_commands_bag": "vinenav.io.bags",
        "write_commands_bag": "vinenav.io.bags",
        "write_frames_bag": "vinenav.io.bags",
        "RealSenseLive": "vinenav.io.realsense",
        "RealSensePlayback": "vinenav.io.realsense",
        "CommandLog": "vinenav.io.commands",
        "read_commands_csv": "vinenav.io.commands",
        "depth_from_image": "vinenav.io.images",
        "rgb_from_image": "vinenav.io.images",
        "OverlayVideo": "vinenav.io.video",
        "BagError": "vinenav.errors",
        "DeviceError": "vinenav.errors",
        "ImageError": "vinenav.errors",
    },
)
