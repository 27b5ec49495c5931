"""Fixtures of the ROS tests; the helpers live in ros_helpers.py (put on sys.path here,
as pytest's importlib mode does not)."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def ros_home(tmp_path_factory: pytest.TempPathFactory) -> str:
    """ROS 1 and ROS 2 write logs under here instead of ~/.ros."""
    path = tmp_path_factory.mktemp("ros_home")
    os.environ["ROS_HOME"] = str(path)
    os.environ["ROS_LOG_DIR"] = str(path / "log")
    return str(path)


@pytest.fixture(scope="session")
def ros2(ros_home: str) -> Iterator[Any]:
    """rclpy, initialised once for the session (ros2_driver.Middleware)."""
    pytest.importorskip("rclpy")
    import ros2_driver

    with ros2_driver.middleware() as mw:
        yield mw


@pytest.fixture(scope="session")
def ros1(ros_home: str) -> Iterator[Any]:
    """A private rosmaster and this process as a rospy node, once for the session (rospy
    allows one init_node per process)."""
    pytest.importorskip("rospy")
    import ros1_driver

    with ros1_driver.middleware(ros_home) as mw:
        yield mw
