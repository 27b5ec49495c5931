"""vinenav: local motion planner for vineyard rows.

``Planner`` turns a depth frame (and an RGB frame for the CNN backup) into a ``Command``;
every error vinenav raises on purpose is a ``VinenavError``. Names load on first use, so
``import vinenav`` stays light (no torch, MuJoCo or ROS)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vinenav._lazy import attach
from vinenav.errors import VinenavError

if TYPE_CHECKING:
    from vinenav.config import load
    from vinenav.core.planner import Planner
    from vinenav.core.settings import VinenavConfig, load_config
    from vinenav.core.types import Command, Detection, Source, Window
    from vinenav.factory import create_planner

__version__ = "0.1.0"

__all__ = [
    "VinenavError",
    "__version__",
    "Command",
    "Detection",
    "Planner",
    "Source",
    "VinenavConfig",
    "Window",
    "create_planner",
    "load",
    "load_config",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        "Planner": "vinenav.core.planner",
        "Command": "vinenav.core.types",
        "Detection": "vinenav.core.types",
        "Source": "vinenav.core.types",
        "Window": "vinenav.core.types",
        "VinenavConfig": "vinenav.core.settings",
        "load_config": "vinenav.core.settings",
        "load": "vinenav.config",
        "create_planner": "vinenav.factory",
    },
)
