"""A kinematic closed loop on ray-cast rows: the signs and the law bring the robot to the lane.

A unicycle (REP 103: yaw > 0 = turned left, angular > 0 turns left) starts off the centre line
and turned; every 0.2 s the planner sees the rendered depth and its command moves the robot.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from vinenav.core.camera import Intrinsics
from vinenav.core.planner import Planner
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import Source
from vinenav.synthetic.scenes import RowScene, render

# Half the D435i resolution (and focal length): the same field of view, 4x fewer rays.
CAM = Intrinsics(width=320, height=240, fx=193.67, fy=193.67, cx=160.96, cy=118.38)
# The frames are rendered with the depth stream's intrinsics (not aligned to colour): the
# planner's metric obstacle check must back-project them with those.
CONFIG = VinenavConfig(camera=replace(VinenavConfig().camera, aligned=False))


@pytest.mark.parametrize(("offset", "yaw_deg"), [(0.3, 15.0), (-0.3, -15.0), (0.3, -10.0)])
def test_robot_returns_towards_the_lane_centre(offset: float, yaw_deg: float) -> None:
    planner = Planner(CONFIG)
    x, yaw, travelled, dt = offset, math.radians(yaw_deg), 0.0, 0.2
    scene = RowScene(noise_k=0.01, invalid_fraction=0.02, sky="far")
    worst = abs(x)
    for step in range(100):  # 20 s
        view = scene.with_(
            lateral_offset_m=x, yaw_deg=math.degrees(yaw), row_end_m=60.0 - travelled
        )
        depth, rgb = render(view, CAM, step)
        cmd = planner.step(depth, rgb, stamp_s=step * dt)
        assert cmd.source is Source.DEPTH, cmd.reason
        yaw += cmd.angular_rad_s * dt
        # Turned left (yaw > 0) and driving forward: the robot moves left, towards -X.
        x -= cmd.linear_m_s * math.sin(yaw) * dt
        travelled += cmd.linear_m_s * math.cos(yaw) * dt
        worst = max(worst, abs(x))
    # The parabolic law turns weakly near d = 0 (d^2), so the robot settles slowly and swings a
    # little: it must stay well inside the lane (a Jackal is 0.43 m wide, the canopy faces are at
    # +-0.95 m) and end nearer the centre line and straighter than it started.
    assert worst < 0.6
    assert abs(x) < 0.2 < abs(offset)
    assert abs(math.degrees(yaw)) < 3.0
    assert travelled > 15.0
