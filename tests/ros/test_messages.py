"""What the nodes publish, as plain data (no middleware)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from vinenav.core.types import Command, Source
from vinenav.ros.config import RosConfig
from vinenav.ros.messages import (
    MESSAGE_CHARS,
    CommandMessages,
    Diagnostics,
    command_messages,
    diagnostic_array,
    diagnostics,
    stamped_commands,
    twist_message,
)
from vinenav.ros.session import ERROR, WARN, Health, Output


def test_twist_stamped_carries_the_frames_stamp_and_the_base_frame() -> None:
    cmd = Command(0.4, -0.25, Source.DEPTH, "window found", d_px=12.0)
    m = command_messages(Output(cmd, stamp_s=2000.1), RosConfig())
    assert stamped_commands(RosConfig()) and m.stamped
    assert (m.linear_x, m.angular_z, m.frame_id) == (0.4, -0.25, "base_link")
    assert m.stamp == (2000, 100_000_000)  # rounded, not 99_999_999
    state = json.loads(m.state)
    assert (state["stamp"], state["source"], state["linear"], state["angular"]) == (
        2000.1,
        "depth",
        0.4,
        -0.25,
    )
    assert m.debug is None


def test_a_bare_twist_and_a_stop_stamped_now() -> None:
    ros = RosConfig(cmd_type="twist", base_frame="chassis")
    m = command_messages(Output(Command.stop("watchdog: stale")), ros)
    assert not stamped_commands(ros) and not m.stamped
    assert (m.linear_x, m.angular_z, m.stamp) == (0.0, 0.0, None)  # None: the node's clock
    assert json.loads(m.state)["reason"] == "watchdog: stale"


def test_the_debug_image_is_rgb8() -> None:
    rgb = np.zeros((2, 3, 3), np.uint8)
    rgb[1, 2] = (10, 20, 30)
    m = command_messages(Output(Command.stop("x"), 1.0, debug_rgb=rgb), RosConfig())
    assert m.debug is not None
    assert (m.debug.encoding, m.debug.height, m.debug.width, m.debug.step) == ("rgb8", 2, 3, 9)
    assert bytes(m.debug.data)[-3:] == b"\x0a\x14\x1e"


def test_diagnostics_are_named_after_the_node_and_kept_to_one_line() -> None:
    d = diagnostics(Health(WARN, "stale", [("pairs", "3")]), "/vinenav")
    assert (d.level, d.name, d.message, d.hardware_id, d.values) == (
        WARN,
        "vinenav: planner",
        "stale",
        "vinenav",
        [("pairs", "3")],
    )
    long = diagnostics(Health(ERROR, "x" * 300, []), "vinenav_b")
    assert long.name == "vinenav_b: planner" and long.message == "x" * MESSAGE_CHARS


def test_twist_message_builds_the_real_ros2_messages() -> None:
    geometry = pytest.importorskip("geometry_msgs.msg")
    m = CommandMessages(0.4, -0.2, True, (12, 5), "base_link", "{}", None, True, None, None)
    msg, header = twist_message(m, geometry.Twist, geometry.TwistStamped)
    assert isinstance(msg, geometry.TwistStamped) and header is msg.header
    assert (msg.twist.linear.x, msg.twist.angular.z, header.frame_id) == (0.4, -0.2, "base_link")
    bare, none = twist_message(replace(m, stamped=False), geometry.Twist, geometry.TwistStamped)
    assert isinstance(bare, geometry.Twist) and none is None
    assert (bare.linear.x, bare.angular.z) == (0.4, -0.2)


def test_diagnostic_array_carries_every_field() -> None:
    diag = pytest.importorskip("diagnostic_msgs.msg")
    d = Diagnostics(2, "vinenav: planner", "stopped: no model", "vinenav", [("mode", "dual")])
    arr = diagnostic_array(d, diag.DiagnosticArray, diag.DiagnosticStatus, diag.KeyValue, b"\x02")
    (status,) = arr.status
    assert (status.level, status.name, status.message, status.hardware_id) == (
        b"\x02",
        "vinenav: planner",
        "stopped: no model",
        "vinenav",
    )
    assert [(kv.key, kv.value) for kv in status.values] == [("mode", "dual")]
