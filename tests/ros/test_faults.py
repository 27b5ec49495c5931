"""Fault injection into a running node (real middleware, real ONNX Runtime): each fault must
give zero velocity with its reason within one frame or the watchdog period, and the node must
drive again once the fault is gone.

The node contract (tests/ros/test_node.py) already injects the camera stopping (both streams:
the watchdog), frames out of order and wrong encodings, steps and sizes; here are the faults it
does not: a burst of dropped colour frames, a frozen camera (the same picture with fresh
stamps) and the model file removed or replaced mid-run. The same faults in a recorded bag go
through ``vinenav replay`` in tests/cli/test_replay_faults.py. Same harness and middlewares as
the node contract (ROS 2 in the main suite, ROS 1 in the ros1 suite).
"""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ros_helpers import lane, lane_pair, next_stamp_ms, rgb_raw, solid, tiny_model

#: the shipped parameter file's ros.watchdog_timeout_s, ros.watchdog_period_s, and
#: planner.max_frozen_s
TIMEOUT_S, PERIOD_S, MAX_FROZEN_S = 0.5, 0.1, 0.5
#: what a shared CI machine may add to the watchdog's own period (the timer is late when the
#: cores are busy); the reason still states the age it saw
SCHEDULING_S = 0.4


@pytest.fixture(
    scope="module",
    params=[
        pytest.param("ros2", marks=pytest.mark.ros2),
        pytest.param("ros1", marks=pytest.mark.ros1),
    ],
)
def middleware(request: pytest.FixtureRequest) -> Any:
    return request.getfixturevalue(request.param)


@pytest.fixture(scope="module")
def node(middleware: Any, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """A node in dual mode without a model, with the shipped parameter file."""
    log = tmp_path_factory.mktemp(f"faults_{middleware.name}") / "node.log"
    driver = middleware.start_node(log, "vinenav_f", "/f", {"planner.model": "none"})
    try:
        yield driver
    finally:
        driver.close()


def _states_since(node: Any, seen: int) -> list[dict[str, Any]]:
    return list(node.states)[seen:]


def test_a_burst_of_dropped_colour_frames_stops_within_the_watchdog_period(node: Any) -> None:
    depth, colour = lane_pair(15.0)
    assert node.state_for(node.send_pair(depth, colour))["source"] == "depth"
    seen = len(node.states)
    # 10 Hz depth, no colour for 1 s: the pairs stop, the depth stream stays fresh
    t0 = time.monotonic()
    for _ in range(10):
        node.send("depth", depth, next_stamp_ms())
        node.spin_until(lambda: False, 0.1)
    watchdog = [s for s in _states_since(node, seen) if s["reason"].startswith("watchdog:")]
    assert watchdog, f"no watchdog stop within {time.monotonic() - t0:.2f} s"
    first = watchdog[0]
    found = re.fullmatch(
        r"watchdog: newest color frame is (\d+\.\d\d) s old \(timeout 0\.50 s\)", first["reason"]
    )
    assert found, first
    # it fires once the age passes the timeout; printed to 0.01 s, 0.501 s reads 0.50
    assert TIMEOUT_S <= float(found[1]) <= TIMEOUT_S + PERIOD_S + SCHEDULING_S
    assert (first["linear"], first["angular"], first["source"]) == (0.0, 0.0, "stop")
    # nothing drove in between: depth frames without a partner give no command
    assert all(s["source"] == "stop" for s in _states_since(node, seen))
    # the colour frames come back: commands flow again
    assert node.state_for(node.send_pair(depth, colour))["source"] == "depth"


def test_a_frozen_camera_stops_within_one_frame_of_planner_max_frozen_s(node: Any) -> None:
    depth, colour = lane_pair(-15.0)
    assert node.state_for(node.send_pair(depth, colour))["source"] == "depth"
    # the driver hangs and re-sends one picture (byte for byte) with fresh stamps, 100 ms
    # apart; send_pair would vary the pixels as a live camera does, so each stream is sent as
    # is. Bit 4 flipped: the picture differs from every frame send_pair makes (it varies the
    # lowest three bits), so the same picture starts with the first frozen frame
    frozen = rgb_raw(lane(-15.0)[1] ^ np.uint8(16))
    stamps = [next_stamp_ms() for _ in range(8)]
    states = []
    for ms in stamps:
        node.send("depth", depth, ms)
        node.send("color", frozen, ms)
        states.append(node.state_for(ms))
    # the same picture for 0.0 ... 0.4 s drives; for 0.6 s it stops (0.5 s is the bound itself:
    # stamps in float seconds may put it a hair either side)
    assert [s["source"] for s in states[:5]] == ["depth"] * 5
    for s in states[6:]:
        assert s["source"] == "stop"
        assert re.fullmatch(
            r"frozen camera: the same frame for 0\.[67]0 s \(planner\.max_frozen_s 0\.5\)",
            s["reason"],
        ), s
    assert node.cmd_for(stamps[6]).twist.linear.x == 0.0
    # a live camera again (pixel noise): it drives
    assert node.state_for(node.send_pair(depth, colour))["source"] == "depth"


def _drives_on_the_cnn(node: Any) -> dict[str, Any]:
    """The node's state for a frame without valid depth and a red picture."""
    return node.state_for(node.send_pair(*solid((255, 0, 0))))


def test_the_model_file_removed_mid_run(node: Any, tmp_path: Path) -> None:
    pytest.importorskip("onnx")  # to build the model (.venv-ros1 has only onnxruntime)
    model = tiny_model(tmp_path)
    assert node.set_param("planner.model", str(model)) is None
    try:
        # no valid depth, a red frame: the CNN says "left", so turn right (cnn.left)
        state = _drives_on_the_cnn(node)
        assert (state["source"], state["linear"], state["angular"]) == ("cnn", 0.3, -0.5)
        model.unlink()
        # the session holds the model in memory: the robot does not notice the file is gone
        assert _drives_on_the_cnn(node)["source"] == "cnn"
        # the next load of it (a restart, or the parameter set again) fails: the very next
        # frame is a stop with the reason, and stays one
        first = _reload(node, model)
        for state in (first, _drives_on_the_cnn(node)):
            assert (state["source"], state["linear"], state["angular"]) == ("stop", 0.0, 0.0)
            assert state["reason"] == (
                f"model '{model}' unavailable: {model}: model file not found"
            ), state
    finally:
        assert node.set_param("planner.model", "none") is None
    assert node.state_for(node.send_pair(*lane_pair(15.0)))["source"] == "depth"


def _reload(node: Any, model: Path) -> dict[str, Any]:
    """Load ``model`` again (the parameter set away and back, as a restart would) and return
    the state of the very next frame."""
    assert node.set_param("planner.model", "none") is None
    assert node.set_param("planner.model", str(model)) is None
    return _drives_on_the_cnn(node)


def test_the_model_file_replaced_mid_run(node: Any, tmp_path: Path) -> None:
    onnx = pytest.importorskip("onnx")
    model = tiny_model(tmp_path)
    # another loadable graph: the same net with its logits scaled by 5 instead of 10
    graph = onnx.load(str(model))
    graph.graph.initializer[0].float_data[:] = [5.0]
    other = graph.SerializeToString()
    assert node.set_param("planner.model", str(model)) is None
    name = re.escape(str(model))
    try:
        assert _drives_on_the_cnn(node)["source"] == "cnn"
        data = model.read_bytes()
        model.write_bytes(data[: len(data) // 2])  # cut in half, as by a failed copy
        assert _drives_on_the_cnn(node)["source"] == "cnn"  # the loaded copy is intact
        state = _reload(node, model)
        assert (state["source"], state["linear"], state["angular"]) == ("stop", 0.0, 0.0)
        assert re.fullmatch(
            rf"model '{name}' unavailable: {name}: not a loadable ONNX model \(.*\)",
            state["reason"],
        ), state
        # a whole, loadable graph that is not the exported one: the sidecar's sha256 says so
        model.write_bytes(other)
        state = _reload(node, model)
        assert (state["source"], state["linear"], state["angular"]) == ("stop", 0.0, 0.0)
        assert re.fullmatch(
            rf"model '{name}' unavailable: {name}: sha256 [0-9a-f]{{16}}\.\.\. does not match "
            r"[0-9a-f]{16}\.\.\. in sidecar tiny\.json: the model file was changed or damaged "
            r"after export",
            state["reason"],
        ), state
    finally:
        assert node.set_param("planner.model", "none") is None
    assert node.state_for(node.send_pair(*lane_pair(15.0)))["source"] == "depth"
