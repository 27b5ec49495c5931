"""What only the ROS 1 node does: the parameter tree on the rosmaster and ``--params-file``.
The behaviour both nodes share is tests/ros/test_node.py. Runs in .venv-ros1, ``-m ros1``."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from ros_helpers import lane_pair

pytestmark = pytest.mark.ros1


@pytest.fixture(scope="module")
def node(ros1: Any, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """The shipped parameter file and ``_planner/model:=none`` on the command line."""
    log = tmp_path_factory.mktemp("ros1_only") / "node.log"
    driver = ros1.start_node(log, "vinenav_d", "/d", {"planner.model": "none"})
    try:
        yield driver
    finally:
        driver.close()


def test_every_parameter_is_on_the_server(node: Any) -> None:
    import rospy

    tree = rospy.get_param(node.fqn)  # /d/vinenav_d: started in the namespace /d
    assert tree["planner"]["model"] == "none"  # from the command line, over the file
    assert tree["ros"]["watchdog_timeout_s"] == 0.5  # from the file
    assert tree["obstacle"]["roi_x"] == [0.0, 1.0]


def test_a_missing_params_file_keeps_the_node_up_and_stopped(ros1: Any, tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    driver = ros1.start_node(
        tmp_path / "node_e.log", "vinenav_e", "/e", {"planner.model": "none"}, params_file=missing
    )
    try:
        state = driver.state_for(driver.send_pair(*lane_pair(0.0)))
        assert (state["source"], state["reason"]) == (
            "stop",
            f"{missing}: configuration file not found",
        )
        assert driver.proc.poll() is None
    finally:
        driver.close()


def test_ros1_defaults_are_what_the_node_uses(ros1: Any, tmp_path: Path) -> None:
    """No parameter file, no topic or type given: the node listens to realsense2_camera's ROS 1
    topics and publishes a plain Twist on cmd_vel (what a Jackal's controller takes; remap
    ``cmd_vel:=/jackal_velocity_controller/cmd_vel``); state is private."""
    driver = ros1.start_node(
        tmp_path / "node_f.log",
        "vinenav_f",
        overrides={"planner.model": "none"},
        twist_stamped=False,
        params_file=None,
    )
    try:
        pubs, subs = driver.node_topics()
        assert subs == {
            "/camera/aligned_depth_to_color/image_raw",
            "/camera/color/image_raw",
            "/camera/aligned_depth_to_color/camera_info",
        }
        assert {"/cmd_vel", "/vinenav_f/state", "/vinenav_f/debug_image"} <= pubs
        ms = driver.send_pair(*lane_pair(15.0))
        assert driver.state_for(ms)["source"] == "depth"
        # the driver listens for geometry_msgs/Twist: TCPROS connects only on the same type
        assert driver.spin_until(lambda: bool(driver.cmds))
        assert type(driver.cmds[-1]).__name__ == "Twist"
    finally:
        driver.close()
