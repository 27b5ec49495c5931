"""Fixtures of the ROS tests; the helpers live in ros_helpers.py (put on sys.path here,
as pytest's importlib mode does not)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def ros_home(tmp_path_factory: pytest.TempPathFactory) -> str:
    """ROS 1 and ROS 2 write logs under here instead of ~/.ros."""
    path = tmp_path_factory.mktemp("ros_home")
    os.environ["ROS_HOME"] = str(path)
    os.environ["ROS_LOG_DIR"] = str(path / "log")
    return str(path)
