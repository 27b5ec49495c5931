"""ROS 2 launch file: the vinenav node with the shipped (or your) parameter file.

    ros2 launch vinenav vinenav.launch.py namespace:=j100_0001 params_file:=my.yaml
    ros2 launch vinenav vinenav.launch.py lifecycle:=true   # a managed node, unconfigured
    ros2 launch /path/to/vinenav/ros/launch/vinenav.launch.py   # pip install, by path

The node is a ``launch_ros`` ``Node``, so a ``PushRosNamespace`` (or ``namespace:=``) above it
moves every topic of the node; it runs the ``vinenav_node`` console script: from the ament
index (``lib/vinenav/`` of a colcon install) when vinenav is there, else from ``PATH`` (a pip
install). :func:`node_command` is the same command line for tests and scripts that start the
node without ``launch``.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

PACKAGE = "vinenav"
EXECUTABLE = "vinenav_node"
NODE_NAME = "vinenav"
# launch/ and params/ sit side by side both in the source tree (vinenav/ros/) and in a
# colcon install (share/vinenav/).
PARAMS_FILE = Path(__file__).resolve().parent.parent / "params" / "vinenav.yaml"


def node_package() -> str | None:
    """``vinenav`` if the ament index has it with its node (colcon), else None (pip: PATH)."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    except ImportError:
        return None
    try:
        prefix = Path(get_package_prefix(PACKAGE))
    except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH is not set
        return None
    return PACKAGE if (prefix / "lib" / PACKAGE / EXECUTABLE).is_file() else None


def node_command(
    params_file: str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
    executable: list[str] | None = None,
    name: str = NODE_NAME,
    namespace: str = "",
    lifecycle: bool = False,
) -> list[str]:
    """The node's command line: parameter file first, then ``-p name:=value`` overrides.
    ``executable`` defaults to this interpreter with ``-m vinenav.ros.ros2_node`` (what the
    console script runs); ``lifecycle``: the managed node (``--lifecycle``)."""
    cmd = list(executable or [sys.executable, "-m", "vinenav.ros.ros2_node"])
    if lifecycle:
        cmd.append("--lifecycle")
    cmd += ["--ros-args", "-r", f"__node:={name}"]
    if namespace:
        cmd += ["-r", f"__ns:={namespace}"]
    cmd += ["--params-file", str(params_file or PARAMS_FILE)]
    for key, value in (overrides or {}).items():
        text = str(value).lower() if isinstance(value, bool) else str(value)
        cmd += ["-p", f"{key}:={text}"]
    return cmd


def generate_launch_description() -> Any:
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument
    from launch.conditions import IfCondition, UnlessCondition
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import LifecycleNode, Node
    from launch_ros.parameter_descriptions import ParameterValue

    args = [
        ("params_file", str(PARAMS_FILE), "parameter YAML (vinenav: ros__parameters: ...)"),
        ("namespace", "", "namespace of the node and its topics (e.g. j100_0001)"),
        ("node_name", NODE_NAME, "node name (the key in the parameter file)"),
        ("use_sim_time", "false", "use /clock (bag replay, simulation)"),
        ("log_level", "info", "debug, info, warn or error"),
        (
            "lifecycle",
            "false",
            "true: a managed node (configure/activate it, e.g. with a lifecycle manager)",
        ),
    ]
    sim_time = ParameterValue(LaunchConfiguration("use_sim_time"), value_type=bool)
    log_args = ["--ros-args", "--log-level", LaunchConfiguration("log_level")]
    common: dict[str, Any] = {
        "package": node_package(),
        "executable": EXECUTABLE,
        "name": LaunchConfiguration("node_name"),
        "namespace": LaunchConfiguration("namespace"),
        "parameters": [LaunchConfiguration("params_file"), {"use_sim_time": sim_time}],
        "output": "screen",
        # SIGINT on shutdown: the node sends a zero command before it exits.
        "sigterm_timeout": "5",
    }
    lifecycle = LaunchConfiguration("lifecycle")
    return LaunchDescription(
        [DeclareLaunchArgument(n, default_value=d, description=t) for n, d, t in args]
        + [
            Node(arguments=log_args, condition=UnlessCondition(lifecycle), **common),
            LifecycleNode(
                arguments=["--lifecycle", *log_args], condition=IfCondition(lifecycle), **common
            ),
        ]
    )
