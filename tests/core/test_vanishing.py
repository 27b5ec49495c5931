"""The geometric cue: vanishing point, bearing, class probabilities and the fusion."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from vinenav.core.camera import Intrinsics
from vinenav.core.settings import CnnControlConfig
from vinenav.core.types import Prediction
from vinenav.core.vanishing import (
    RowDirection,
    VanishingConfig,
    bearing_probabilities,
    estimate,
    fuse,
    row_prediction,
)


def rays_from(vx: float, vy: float, w: int = 320, h: int = 240) -> np.ndarray:
    """Bright lines on black from the image's bottom and sides towards (vx, vy)."""
    img = np.zeros((h, w, 3), np.uint8)
    for x_end in (-300, -120, 40, 200, 380, 560, 800):
        # The far end stays 40 px short of the point: a line need not reach it to count.
        p0 = np.array([x_end, h + 40.0])
        p1 = p0 + 0.85 * (np.array([vx, vy]) - p0)
        cv2.line(img, tuple(int(v) for v in p0), tuple(int(v) for v in p1), (255, 255, 255), 2)
    return img


def test_lines_meeting_in_the_frame_give_their_meeting_point_and_its_bearing() -> None:
    # fx 200, principal point (160, 120): a point 100 px left of it at the horizon is a row
    # running atan(100 / 200) = 26.57 deg left of the optical axis.
    found = estimate(rays_from(60.0, 120.0), fx=200.0, cx=160.0, cy=120.0)
    assert found is not None
    assert found.vx_px == pytest.approx(60.0, abs=3.0)
    assert found.vy_px == pytest.approx(120.0, abs=3.0)
    assert math.degrees(found.bearing_rad) == pytest.approx(26.57, abs=1.0)
    assert found.confidence > 0.5


def test_the_bearing_is_exact_under_pitch() -> None:
    # Pitch moves the point up or down, not the bearing: vx - cx = -100 px at vy = cy - 80
    # means atan2(100, hypot(200, 80)) = 24.9 deg.
    found = estimate(rays_from(60.0, 40.0), fx=200.0, cx=160.0, cy=120.0)
    assert found is not None
    assert math.degrees(found.bearing_rad) == pytest.approx(24.90, abs=1.0)


def test_a_mirrored_frame_gives_the_opposite_bearing() -> None:
    # The point (230, 110) with fx 250 at (159.5, 119.5): atan2(-70.5, hypot(250, 9.5)) =
    # -15.74 deg; its mirror (89, 110) +15.74 deg. (Hough segments are not exactly mirror
    # symmetric, so each is checked against the truth.)
    img = rays_from(230.0, 110.0)
    a = estimate(img, fx=250.0, cx=159.5, cy=119.5)
    b = estimate(img[:, ::-1], fx=250.0, cx=159.5, cy=119.5)
    assert a is not None and b is not None
    assert math.degrees(a.bearing_rad) == pytest.approx(-15.74, abs=1.5)
    assert math.degrees(b.bearing_rad) == pytest.approx(15.74, abs=1.5)


def test_a_frame_without_lines_gives_nothing() -> None:
    assert estimate(np.full((240, 320, 3), 128, np.uint8), 200.0, 160.0, 120.0) is None
    assert fuse(None, None) is None


def test_bearing_probabilities_follow_rep_103() -> None:
    # A row running right of the axis (bearing < 0): the camera points at the left side.
    assert bearing_probabilities(math.radians(-30)).argmax() == 0
    assert bearing_probabilities(0.0).argmax() == 1
    assert bearing_probabilities(math.radians(30)).argmax() == 2
    # On the boundary: left 1/2; right 1 / (1 + e^(20/3)) = 0.00127; centre the rest.
    p = bearing_probabilities(math.radians(-10))
    assert p == pytest.approx([0.5, 0.49873, 0.00127], abs=1e-5)
    assert bearing_probabilities(math.radians(-10), VanishingConfig(boundary_deg=20)).argmax() == 1


def test_fusion_weights_by_confidence() -> None:
    cue = RowDirection(0.0, 0.0, math.radians(-30.0), 0.5, 8)
    out = fuse(np.array([0.2, 0.6, 0.2]), cue, net_bearing_rad=None)
    assert out is not None
    # The cue's vote at -30 deg is [0.99873, 0.00127, 0] (20 deg past the boundary, softness
    # 3 deg); leaned to uniform by its confidence, 0.5 * p + 0.5 / 3, it weighs 0.5, the
    # network 0.6: left (0.6 * 0.2 + 0.5 * 0.66603) / 1.1 = 0.41183.
    assert out.probabilities == pytest.approx([0.41183, 0.40332, 0.18485], abs=1e-4)
    assert out.bearing_rad == pytest.approx(math.radians(-30.0))
    both = fuse(np.array([0.2, 0.6, 0.2]), cue, net_bearing_rad=math.radians(-20.0))
    assert both is not None and both.bearing_rad is not None
    # (0.6 * -20 + 0.5 * -30) / 1.1 = -24.545 deg
    assert math.degrees(both.bearing_rad) == pytest.approx(-24.545, abs=1e-3)
    alone = fuse(np.array([0.2, 0.6, 0.2]), cue, cue_weight=0.0)
    assert alone is not None
    assert alone.probabilities == pytest.approx([0.2, 0.6, 0.2])


def test_row_prediction_by_mode() -> None:
    intr = Intrinsics(width=320, height=240, fx=200.0, fy=200.0, cx=160.0, cy=120.0)
    img = rays_from(60.0, 120.0)  # bearing +26.6 deg: the camera points at the right side
    net = Prediction.of(np.array([0.7, 0.2, 0.1]), bearing_rad=-0.3)
    off = row_prediction(net, img, intr, CnnControlConfig(cue="off"))
    assert off is net
    alone = row_prediction(net, img, intr, CnnControlConfig(cue="alone"))
    assert alone.probabilities.argmax() == 2
    # +26.6 deg worked out from the rays, to the refinement's half a degree.
    assert alone.bearing_rad == pytest.approx(math.atan2(160.0 - 60.0, 200.0), abs=0.01)
    fused = row_prediction(net, img, intr, CnnControlConfig(cue="fuse"))
    # The fused bearing lies between the network's and the cue's.
    assert net.bearing_rad is not None and alone.bearing_rad is not None
    assert fused.bearing_rad is not None
    assert net.bearing_rad < fused.bearing_rad < alone.bearing_rad
    blank = np.zeros((240, 320, 3), np.uint8)
    nothing = row_prediction(None, blank, intr, CnnControlConfig(cue="alone"))
    assert nothing.probabilities == pytest.approx([1 / 3] * 3)
    assert nothing.bearing_rad is None
    broken = Prediction.of(np.array([np.nan, 0.0, 1.0]))
    bad = row_prediction(broken, img, intr, CnnControlConfig(cue="fuse"))
    assert np.isnan(bad.probabilities[0])  # the planner refuses a broken network output


def test_the_cue_setting_is_checked() -> None:
    from vinenav.config import from_mapping
    from vinenav.errors import ConfigError

    with pytest.raises(
        ConfigError, match=r"^cnn.cue: 'maybe' is not one of 'off', 'fuse', 'alone'$"
    ):
        from_mapping(CnnControlConfig, {"cue": "maybe"}, "cnn")
    with pytest.raises(ConfigError, match=r"^cnn.cue_weight: 11.0 is above the maximum 10.0$"):
        from_mapping(CnnControlConfig, {"cue_weight": 11}, "cnn")


def test_the_planner_steers_on_the_cue_alone_without_a_model() -> None:
    from dataclasses import replace

    from vinenav.core.planner import Planner
    from vinenav.core.settings import VinenavConfig
    from vinenav.core.types import Source
    from vinenav.datasets.proxy import ProxyScene, render

    base = VinenavConfig()
    config = replace(
        base,
        planner=replace(base.planner, mode="cnn", max_frozen_s=0.0),
        cnn=replace(base.cnn, cue="alone"),
    )
    intr = Intrinsics(width=320, height=240, fx=184.75, fy=184.75, cx=159.5, cy=119.5)  # 82 deg
    planner = Planner(config, None)
    depth = np.zeros((240, 320), np.uint16)
    # Turned 30 deg to the left: the camera points at the left side, so it turns right.
    rgb = render(ProxyScene(yaw_deg=30.0, hfov_deg=82.0, seed=5), (240, 320))
    cmd = planner.plan(depth, rgb, stamp_s=0.0, intrinsics=intr)
    assert cmd.source is Source.CNN
    assert "cue left" in cmd.reason
    assert cmd.angular_rad_s < 0
    # A frame with no lines: the cue has nothing, so the robot stops and says so.
    planner.reset()
    blank = np.full((240, 320, 3), 90, np.uint8)
    stop = planner.plan(depth, blank, stamp_s=1.0, intrinsics=intr)
    assert stop.is_stop
    assert stop.reason.endswith("cue left 0.33 below 0.60")
