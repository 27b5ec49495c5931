from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest

from vinenav.core.types import Command, MountState, RowEnd, Source, Window
from vinenav.ros.convert import split_stamp, state_dict, state_json


@pytest.mark.parametrize(
    ("stamp", "expected"),
    [(12.5, (12, 500_000_000)), (100.1, (100, 100_000_000)), (7.9999999999, (8, 0)), (0.0, (0, 0))],
)
def test_split_stamp(stamp: float, expected: tuple[int, int]) -> None:
    assert split_stamp(stamp) == expected


def test_state_json_fields() -> None:
    win = Window(x=10, y=5, w=20, h=8, area=160, d_px=-12.0)
    cmd = Command(0.8, 0.2, Source.DEPTH, "window found", d_px=-12.0, window=win, elapsed_s=0.0015)
    state = json.loads(state_json(cmd, 4.25))
    assert state == {
        "stamp": 4.25,
        "source": "depth",
        "linear": 0.8,
        "angular": 0.2,
        "d_px": -12.0,
        "reason": "window found",
        "probabilities": None,
        "window": {"x": 10, "y": 5, "w": 20, "h": 8, "area": 160},
        "elapsed_ms": 1.5,
        "mount": None,
        "row_end": None,
        "lateral_m": None,
        "heading_rad": None,
    }
    mount = MountState(0.4, -5.0, 1.0, True, fits=3, rejected=1, seen=(0.40004, -4.99996, 1.0))
    state = json.loads(state_json(replace(cmd, mount=mount), 4.25))
    assert state["mount"] == {
        "height_m": 0.4,
        "pitch_deg": -5.0,
        "roll_deg": 1.0,
        "estimated": True,
        "fits": 3,
        "rejected": 1,
        "seen": [0.4, -5.0, 1.0],
    }
    typed = replace(
        cmd, row_end=RowEnd(3.21749, True, True, 2), lateral_m=-0.123456, heading_rad=0.031
    )
    state = json.loads(state_json(typed, 4.25))
    assert state["row_end"] == {"distance_m": 3.217, "ending": True, "event": True, "rows": 2}
    assert (state["lateral_m"], state["heading_rad"]) == (-0.1235, 0.031)


def test_state_probabilities_by_label_and_nan_is_null() -> None:
    cmd = Command(
        0.3, -0.5, Source.CNN, "cnn left 0.70", d_px=math.nan, probabilities=(0.7, 0.2, 0.1)
    )
    state = state_dict(cmd, None)
    assert state["probabilities"] == {"left": 0.7, "center": 0.2, "right": 0.1}
    assert state["d_px"] is None
    assert '"d_px": null' in state_json(cmd, None)
