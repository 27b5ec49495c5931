"""What the nodes publish, as plain data: the command, the state text, the debug image and the
diagnostics status, without importing ROS.

Every choice is made here (Twist or TwistStamped, which stamp, which frame id, what the
diagnostics say); a node only copies these fields into its middleware's messages.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from vinenav.core.types import Command, Source
from vinenav.io.images import ImageFields, rgb_to_fields
from vinenav.ros.config import RosConfig
from vinenav.ros.convert import split_stamp, state_json
from vinenav.ros.session import Health, Output

#: diagnostic_msgs/DiagnosticStatus messages are meant for one line in a monitor
MESSAGE_CHARS = 240


def stamped_commands(ros: RosConfig) -> bool:
    """True: geometry_msgs/TwistStamped commands (frame_id ``ros.base_frame``); False: Twist."""
    return ros.cmd_type == "twist_stamped"


#: The node's private Float32 telemetry topics (``~/NAME``; ROS 1 ``~NAME``), next to
#: ``source`` (String) and ``row_end`` (UInt32): one :class:`Telemetry` field each.
FLOAT_TOPICS = ("lateral_offset_m", "heading_error_rad", "confidence")


@dataclass(frozen=True)
class Telemetry:
    """The typed topics of one planned frame (std_msgs/Float32, String, UInt32).

    NaN where the frame gave no value: ``lateral_offset_m`` is :attr:`Command.lateral_m`
    (REP 103: > 0 the robot is left of the lane centre), ``heading_error_rad``
    :attr:`Command.heading_rad` (> 0 the row end lies to the left). ``confidence``: the
    CNN's top probability for a CNN command, 1 for a depth-window command, 0 for a stop.
    ``row_end``: the number of row ends so far, on the one frame a row end is declared
    (None on every other frame).
    """

    lateral_offset_m: float
    heading_error_rad: float
    confidence: float
    source: str
    row_end: int | None


def _value(x: float | None) -> float:
    return math.nan if x is None or not math.isfinite(x) else float(x)


def telemetry(cmd: Command, row_end: int | None = None) -> Telemetry:
    """The typed topics' values of ``cmd``; ``row_end``: the row-end count on an event frame."""
    if cmd.source == Source.CNN and cmd.probabilities is not None:
        confidence = float(max(cmd.probabilities))
    else:
        confidence = 1.0 if cmd.source == Source.DEPTH else 0.0
    return Telemetry(
        lateral_offset_m=_value(cmd.lateral_m),
        heading_error_rad=_value(cmd.heading_rad),
        confidence=confidence,
        source=cmd.source.value,
        row_end=row_end,
    )


@dataclass(frozen=True)
class CommandMessages:
    """One :class:`Output`, ready to publish: the command, the state and the debug image."""

    linear_x: float  # Twist.linear.x, m/s
    angular_z: float  # Twist.angular.z, rad/s (REP 103: positive turns left)
    stamped: bool  # TwistStamped with a header, else a bare Twist
    stamp: tuple[int, int] | None  # (sec, nanosec) of the frames; None: the node's clock now
    frame_id: str  # the TwistStamped header's frame_id
    state: str  # std_msgs/String for the state topic (JSON)
    debug: ImageFields | None  # sensor_msgs/Image rgb8, stamped like the command
    drive: bool  # False (disabled): publish the state only
    telemetry: Telemetry | None  # planned frames only (not the watchdog's or a shutdown's)
    block: str | None  # ~/block_state (JSON) with ros.block_follow, planned frames only


def command_messages(out: Output, ros: RosConfig) -> CommandMessages:
    cmd = out.command
    return CommandMessages(
        linear_x=float(cmd.linear_m_s),
        angular_z=float(cmd.angular_rad_s),
        stamped=stamped_commands(ros),
        stamp=None if out.stamp_s is None else split_stamp(out.stamp_s),
        frame_id=ros.base_frame,
        state=state_json(cmd, out.stamp_s, {"enabled": out.drive, **out.info}),
        drive=out.drive,
        telemetry=telemetry(cmd, out.row_end) if out.stamp_s is not None else None,
        block=json.dumps(out.info["block"]) if "block" in out.info else None,
        debug=None if out.debug_rgb is None else rgb_to_fields(out.debug_rgb),
    )


@dataclass(frozen=True)
class Diagnostics:
    """The fields of one diagnostic_msgs/DiagnosticStatus (the level as an int: ROS 2's
    message wants it as one byte)."""

    level: int
    name: str
    message: str
    hardware_id: str
    values: list[tuple[str, str]]


def diagnostics(health: Health, node_name: str) -> Diagnostics:
    """The planner's status on /diagnostics, named after the node (``vinenav: planner``)."""
    return Diagnostics(
        level=health.level,
        name=f"{node_name.lstrip('/')}: planner",
        message=health.message[:MESSAGE_CHARS],
        hardware_id="vinenav",
        values=list(health.values),
    )


def twist_message(m: CommandMessages, twist_type: Any, stamped_type: Any) -> tuple[Any, Any]:
    """The command as a middleware message built from its Twist / TwistStamped classes, and the
    header the node stamps with its own time type (None for a bare Twist)."""
    twist = twist_type()
    twist.linear.x, twist.angular.z = m.linear_x, m.angular_z
    if not m.stamped:
        return twist, None
    msg = stamped_type(twist=twist)
    msg.header.frame_id = m.frame_id
    return msg, msg.header


def telemetry_messages(
    t: Telemetry, float32_type: Any, string_type: Any, uint32_type: Any
) -> list[tuple[str, Any]]:
    """(topic key, message) for each typed telemetry topic of one frame, built from the
    middleware's std_msgs classes; ``row_end`` only on the frame a row end is declared."""
    out: list[tuple[str, Any]] = [(n, float32_type(data=getattr(t, n))) for n in FLOAT_TOPICS]
    out.append(("source", string_type(data=t.source)))
    if t.row_end is not None:
        out.append(("row_end", uint32_type(data=t.row_end)))
    return out


def diagnostic_array(
    d: Diagnostics, array_type: Any, status_type: Any, key_value_type: Any, level: Any
) -> Any:
    """A DiagnosticArray from the middleware's classes; ``level`` in the type its message wants
    (ROS 2: one byte, ROS 1: an int). The node stamps the header."""
    status = status_type(
        level=level,
        name=d.name,
        message=d.message,
        hardware_id=d.hardware_id,
        values=[key_value_type(key=k, value=v) for k, v in d.values],
    )
    return array_type(status=[status])
