"""Command -> message values (the state topic, header stamps), without importing ROS.

Images are decoded and encoded by :mod:`vinenav.io.images`, the one codec.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

from vinenav.core.planner import telemetry_record
from vinenav.core.types import LABELS, Command


def split_stamp(stamp_s: float) -> tuple[int, int]:
    """Seconds as (sec, nanosec) for a ROS header."""
    sec = math.floor(stamp_s)
    nsec = int(round((stamp_s - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return int(sec), nsec


def _finite(x: float | None) -> float | None:
    # JSON has no NaN; a missing value is clearer than a parse error downstream.
    return None if x is None or not math.isfinite(x) else float(x)


def state_dict(cmd: Command, stamp_s: float | None) -> dict[str, Any]:
    """What the state topic carries, as a JSON-ready dict."""
    probs = None
    if cmd.probabilities is not None:
        probs = {
            label: _finite(round(float(p), 4))
            for label, p in zip(LABELS, cmd.probabilities, strict=False)
        }
    return {
        "stamp": stamp_s,
        "source": cmd.source.value,
        "linear": _finite(cmd.linear_m_s),
        "angular": _finite(cmd.angular_rad_s),
        "d_px": _finite(cmd.d_px),
        "reason": cmd.reason,
        "probabilities": probs,
        "window": cmd.window.as_dict() if cmd.window is not None else None,
        "elapsed_ms": round(cmd.elapsed_s * 1000.0, 3),
        # The camera mount the obstacle check and lane term used (vinenav.core.ground).
        "mount": cmd.mount.as_dict() if cmd.mount is not None else None,
        # Row end (vinenav.core.rowend), lane offset m and heading error rad (REP 103).
        **telemetry_record(cmd),
    }


def state_json(cmd: Command, stamp_s: float | None, extra: Mapping[str, Any] | None = None) -> str:
    """The state topic's text; ``extra`` (the node's switch, the intrinsics used) joins it."""
    return json.dumps({**state_dict(cmd, stamp_s), **(extra or {})}, allow_nan=False)
