"""What only the ROS 2 node does: rclpy's parameter descriptors and parameters of its own.
The behaviour both nodes share is tests/ros/test_node.py."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

pytestmark = pytest.mark.ros2


@pytest.fixture(scope="module")
def node(ros2: Any, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    log = tmp_path_factory.mktemp("ros2_only") / "node.log"
    driver = ros2.start_node(log, "vinenav_d", "/d", {"planner.model": "none"})
    try:
        yield driver
    finally:
        driver.close()


def test_parameters_are_described(node: Any) -> None:
    assert node.params.wait_for_services(timeout_sec=10.0)
    future = node.params.describe_parameters(["control.max_linear_m_s", "ros.cmd_topic"])
    assert node.spin_until(future.done, 10.0)
    lin, topic = future.result().descriptors
    assert lin.description == "linear velocity at d = 0"
    assert lin.additional_constraints == ">= 0.0; <= 2.0"
    assert not lin.read_only and topic.read_only


def test_rclpys_own_parameters_are_left_to_rclpy(node: Any) -> None:
    assert node.set_param("use_sim_time", True) is None
    assert node.get_param("use_sim_time") is True
