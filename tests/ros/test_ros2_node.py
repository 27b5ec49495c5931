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


def test_descriptor_ranges_are_the_specs_bounds(node: Any) -> None:
    """FloatingPointRange / IntegerRange (rqt_reconfigure and Foxglove sliders) from the
    config's limits, for every bounded key; unbounded keys have none."""
    from vinenav.ros.params import param_specs

    specs = param_specs()
    assert node.params.wait_for_services(timeout_sec=10.0)
    future = node.params.describe_parameters([s.name for s in specs])
    assert node.spin_until(future.done, 10.0)
    described = dict(zip([s.name for s in specs], future.result().descriptors, strict=True))
    lin = described["control.max_linear_m_s"].floating_point_range[0]
    assert (lin.from_value, lin.to_value, lin.step) == (0.0, 2.0, 0.0)  # ge 0.0, le 2.0
    down = described["detector.downsample"].integer_range[0]
    assert (down.from_value, down.to_value, down.step) == (1, 16, 1)  # ge 1, le 16
    depth = described["camera.max_depth_mm"].integer_range[0]
    assert (depth.from_value, depth.to_value) == (1, 65535)  # gt 0: the first integer above
    assert list(described["ros.queue_size"].integer_range) == []  # ge 1 only: no range
    for spec in specs:
        d = described[spec.name]
        ranges = list(d.floating_point_range) + list(d.integer_range)
        if spec.bounds is None:
            assert ranges == [], spec.name
        else:
            (r,) = ranges
            assert (r.from_value, r.to_value) == spec.bounds, spec.name
