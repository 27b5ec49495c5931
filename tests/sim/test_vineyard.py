"""Procedural vineyards: seeded, distinct presets, row geometry worked out by hand."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vinenav.sim import gl  # noqa: F401

import mujoco  # noqa: E402  isort: skip

from vinenav.sim.camera import CameraPose, RgbdCamera  # noqa: E402
from vinenav.sim.vineyard import PRESETS, generate  # noqa: E402

pytestmark = pytest.mark.sim


def test_at_least_four_distinct_presets() -> None:
    assert len(PRESETS) >= 4
    soils = {p.soil for p in PRESETS.values()}
    assert len(soils) == len(PRESETS)
    assert PRESETS["dormant"].leaf_density == 0.0 and PRESETS["dormant"].canes_per_vine > 0


def test_same_seed_same_vineyard_and_same_frames() -> None:
    a = generate("full_canopy", 7, length_m=8.0)
    b = generate("full_canopy", 7, length_m=8.0)
    c = generate("full_canopy", 8, length_m=8.0)
    assert a.xml == b.xml
    assert a.xml != c.xml
    np.testing.assert_array_equal(a.circles, b.circles)
    pose = CameraPose(1.0, 0.0, 0.45, yaw=0.1)
    frames = []
    for vy in (a, b):
        with RgbdCamera(mujoco.MjModel.from_xml_string(vy.xml), color_size=(160, 120)) as cam:
            frames.append(cam.render(pose))
    assert frames[0][0].tobytes() == frames[1][0].tobytes()
    assert frames[0][1] is not None and frames[1][1] is not None
    assert frames[0][1].tobytes() == frames[1][1].tobytes()


def test_straight_row_geometry() -> None:
    style = replace(PRESETS["full_canopy"], curvature_m=(0.0, 0.0), slope=(0.0, 0.0))
    vy = generate(style, 3, length_m=10.0)
    assert vy.centerline_y(4.0) == pytest.approx(0.0)
    assert vy.lateral_offset(4.0, 0.3) == pytest.approx(0.3)
    assert vy.heading_error(4.0, math.radians(10)) == pytest.approx(math.radians(10))
    # Row centres lie at +-spacing/2 and +-3*spacing/2 for two rows per side.
    s = vy.spacing_m
    assert sorted(vy.row_offsets()) == pytest.approx([-1.5 * s, -0.5 * s, 0.5 * s, 1.5 * s])
    # Every collision shape (trunk, post, leaf) belongs to a row, never to the lane.
    nearest = np.min(np.abs(vy.circles[:, 1, None] - np.array(vy.row_offsets())[None]), axis=1)
    assert np.all(nearest < 0.5)
    assert np.all((vy.circles[:, 0] >= -0.2) & (vy.circles[:, 0] <= 10.2))


def test_curved_row_heading_follows_the_centre_line() -> None:
    style = replace(PRESETS["full_canopy"], curvature_m=(0.5, 0.5))
    vy = generate(style, 4, length_m=20.0)
    x, h = 5.0, 1e-5
    slope = (vy.centerline_y(x + h) - vy.centerline_y(x - h)) / (2 * h)
    assert vy.centerline_heading(x) == pytest.approx(math.atan(slope), abs=1e-6)
    assert vy.heading_error(x, float(vy.centerline_heading(x)) + 2 * math.pi) == pytest.approx(
        0.0, abs=1e-9
    )


def test_obstacle_is_placed_in_the_lane() -> None:
    vy = generate("young_leaves", 5, length_m=12.0, obstacle="person", obstacle_x=6.0)
    (ob,) = vy.obstacles
    assert ob.kind == "person" and ob.x == 6.0
    assert abs(vy.lateral_offset(ob.x, ob.y)) <= 0.1
    wide = generate("young_leaves", 5, length_m=12.0, obstacle="box", obstacle_offset_m=0.0)
    assert wide.obstacles[0].y == pytest.approx(float(wide.centerline_y(wide.obstacles[0].x)))


def test_bad_arguments_are_named() -> None:
    with pytest.raises(
        ValueError, match=r"unknown vineyard preset 'vineyard_on_mars' \(known: full_canopy"
    ):
        generate("vineyard_on_mars", 1)
    with pytest.raises(ValueError, match=r"obstacle must be 'person' or 'box', got 'cow'"):
        generate("full_canopy", 1, obstacle="cow")
    with pytest.raises(ValueError, match=r"row length must be at least 2 m, got 1.0"):
        generate("full_canopy", 1, length_m=1.0)


def test_view_culling_changes_no_pixel() -> None:
    vy = generate("tall_trellis_red_soil", 2, length_m=12.0)
    model = mujoco.MjModel.from_xml_string(vy.xml)
    pose = CameraPose(4.0, 0.2, 0.5, yaw=0.3, pitch=-0.1)
    with RgbdCamera(model, color_size=(200, 150)) as cam:
        culled = cam.render(pose)
        assert np.count_nonzero(model.geom_group == 5) > model.ngeom // 4  # work was saved
        cam._cull_ok[:] = False
        full = cam.render(pose)
    assert culled[0].tobytes() == full[0].tobytes()
    assert culled[1] is not None and full[1] is not None
    assert culled[1].tobytes() == full[1].tobytes()


def test_render_bench_reports_every_figure() -> None:
    from vinenav.bench.render import bench_render

    out = bench_render(quick=True)
    assert out["frames"] == 10 and out["geoms"] > 1000
    for key in ("aligned_640x480_fps", "separate_640x480_fps", "color_224x224_fps", "env_step_fps"):
        assert out[key] > 0
