"""ROS 2 launch file: the vinenav node with the shipped (or your) parameter file.

    ros2 launch /path/to/vinenav/ros/launch/vinenav.launch.py params_file:=my.yaml

vinenav is a pip package, not an ament one, so the node runs as
``python -m vinenav.ros.ros2_node`` with the interpreter that has vinenav installed
(``python`` launch argument, default: the one running the launch file).
:func:`node_command` builds that command line; the tests run it as it is.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

PARAMS_FILE = Path(__file__).resolve().parent.parent / "params" / "vinenav.yaml"


def node_command(
    params_file: str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
    python: str = sys.executable,
    name: str = "vinenav",
) -> list[str]:
    """The node's command line: parameter file first, then ``-p name:=value`` overrides."""
    cmd = [python, "-m", "vinenav.ros.ros2_node", "--ros-args", "-r", f"__node:={name}"]
    cmd += ["--params-file", str(params_file or PARAMS_FILE)]
    for key, value in (overrides or {}).items():
        text = str(value).lower() if isinstance(value, bool) else str(value)
        cmd += ["-p", f"{key}:={text}"]
    return cmd


def generate_launch_description() -> Any:
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, ExecuteProcess
    from launch.substitutions import LaunchConfiguration

    params = LaunchConfiguration("params_file")
    python = LaunchConfiguration("python")
    cmd: list[Any] = node_command(params_file="PARAMS", python="PYTHON")
    cmd = [params if c == "PARAMS" else python if c == "PYTHON" else c for c in cmd]
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "params_file", default_value=str(PARAMS_FILE), description="parameter YAML"
            ),
            DeclareLaunchArgument(
                "python", default_value=sys.executable, description="interpreter with vinenav"
            ),
            # SIGINT on shutdown: the node sends a zero command before it exits.
            ExecuteProcess(cmd=cmd, output="screen", sigterm_timeout="5", name="vinenav"),
        ]
    )
