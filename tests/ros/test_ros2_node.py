"""What only the ROS 2 node does: rclpy's parameter descriptors and parameters of its own.
The behaviour both nodes share is tests/ros/test_node.py."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from ros_helpers import lane_pair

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


def test_lifecycle_transitions_and_inactive_is_silent(ros2: Any, tmp_path: Path) -> None:
    """``--lifecycle`` (launch: ``lifecycle:=true``): a managed node driven through its
    lifecycle_msgs services as a lifecycle manager does. Unconfigured: no topics; inactive:
    frames are taken but nothing is published; active: it drives; deactivate: one zero, then
    silence; cleanup: the topics go; shutdown: finalized."""
    overrides = {"planner.model": "none"}
    driver = ros2.start_node(tmp_path / "node_l.log", "vinenav_l", "/l", overrides, lifecycle=True)
    try:
        # Discovery first (node_topics sees nothing of a node it has not found yet): every
        # lifecycle node publishes its transition events, unconfigured too.
        events = "/l/vinenav_l/transition_event"
        assert driver.spin_until(lambda: events in driver.node_topics()[0], 10.0)
        pubs, _ = driver.node_topics()
        assert "/l/cmd_vel" not in pubs and "/l/vinenav_l/state" not in pubs
        assert driver.transition("activate") is False  # not from unconfigured
        assert driver.transition("configure")
        assert driver.lifecycle_state() == "inactive"
        assert driver.spin_until(lambda: "/l/cmd_vel" in driver.node_topics()[0], 10.0)
        for _ in range(5):  # inactive: no state, no command, no watchdog zero
            driver.send_pair(*lane_pair(15.0))
        driver.spin_until(lambda: bool(driver.cmds or driver.states), 1.5)
        assert (driver.cmds, driver.states) == ([], [])

        assert driver.transition("activate")
        assert driver.lifecycle_state() == "active"
        driver.wait_answering()  # frames get a state and a command
        ms = driver.send_pair(*lane_pair(15.0))
        assert driver.state_for(ms)["source"] == "depth"
        assert driver.cmd_for(ms).twist.linear.x > 0.0

        seen = len(driver.cmds)
        assert driver.transition("deactivate")
        assert driver.lifecycle_state() == "inactive"
        assert driver.spin_until(lambda: len(driver.cmds) > seen, 5.0)
        assert (driver.cmds[-1].twist.linear.x, driver.cmds[-1].twist.angular.z) == (0.0, 0.0)
        after, states = len(driver.cmds), len(driver.states)
        assert driver.states[-1]["reason"] == "deactivated (lifecycle)"
        for _ in range(5):
            driver.send_pair(*lane_pair(15.0))
        driver.spin_until(lambda: len(driver.cmds) > after, 1.5)
        assert (len(driver.cmds), len(driver.states)) == (after, states)

        assert driver.transition("cleanup")
        assert driver.lifecycle_state() == "unconfigured"
        assert driver.spin_until(lambda: "/l/cmd_vel" not in driver.node_topics()[0], 10.0)
        # parameters stay settable (and validated) while unconfigured
        assert driver.set_param("control.max_linear_m_s", 0.5) is None
        assert driver.transition("configure") and driver.transition("activate")
        driver.wait_answering()
        assert driver.get_param("control.max_linear_m_s") == 0.5
        assert driver.transition("deactivate")
        assert driver.transition("shutdown")
        assert driver.lifecycle_state() == "finalized"
    finally:
        driver.close()


def test_unquoted_off_in_a_params_file_reaches_the_node_as_the_word(tmp_path: Path) -> None:
    """rcl parses YAML 1.1: `cue: off` arrives as the boolean False; the node takes the word."""
    import subprocess
    import sys

    params = tmp_path / "p.yaml"
    params.write_text("vinenav:\n  ros__parameters:\n    cnn:\n      cue: off\n")
    code = (
        "import rclpy\n"
        "from rclpy.node import Node\n"
        "from vinenav.ros.ros2_node import declare_parameters\n"
        f"rclpy.init(args=['--ros-args', '--params-file', {str(params)!r}])\n"
        "node = Node('vinenav')\n"
        "state = declare_parameters(node)\n"
        "cue = state.config.planner.cnn.cue\n"
        "print(repr(node.get_parameter('cnn.cue').value), cue, state.error)\n"
        "node.destroy_node()\n"
        "rclpy.shutdown()\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "off", "None"]
