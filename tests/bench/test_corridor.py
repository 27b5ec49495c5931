"""The independent corridor generator: hand-worked ground truth, ray-cast depths, the sensor."""

from __future__ import annotations

import ast
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from vinenav.bench import corridor
from vinenav.bench.corridor import Box, Corridor, draw, path_clear_m, render, true_depth_m, truth
from vinenav.core.camera import Intrinsics

CAM = Intrinsics()  # the paper's Table 4 depth intrinsics
# A straight row, camera between the canopy's bottom and top, nothing else in the scene.
PLAIN = Corridor(
    height_m=0.6, row_length_m=40.0, spacing_m=3.0, canopy_thickness_m=0.5, canopy_bottom_m=0.4
)


def test_it_shares_no_code_with_the_simulator_or_the_tuned_scenes() -> None:
    path = Path(corridor.__file__)
    imported = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module:
            imported.add(node.module)
        elif isinstance(node, ast.Import):
            imported |= {a.name for a in node.names}
    assert {m for m in imported if m.startswith("vinenav")} == {"vinenav.core.camera"}


def test_a_centred_level_camera_sees_the_row_end_at_cx() -> None:
    t = truth(PLAIN, CAM)
    assert t["row_end_u"] == pytest.approx(CAM.cx)
    assert t["row_end_v"] == pytest.approx(CAM.cy)
    assert t["target_u"] == pytest.approx([CAM.cx, CAM.cx])
    # The inner faces 1.25 m either side at 40 m: fx * 1.25 / 40 px.
    half = CAM.fx * 1.25 / 40.0
    assert t["opening_u"] == pytest.approx([CAM.cx - half, CAM.cx + half])
    assert not t["opening_cut"] and not t["washed"] and t["obstacle"] is None


@pytest.mark.parametrize("yaw_deg", [-25.0, -10.0, 5.0, 20.0])
def test_yaw_moves_the_row_end_by_fx_tan_yaw(yaw_deg: float) -> None:
    # Turned left (yaw > 0) the row end moves right.
    t = truth(dataclasses.replace(PLAIN, yaw_deg=yaw_deg), CAM)
    assert t["row_end_u"] == pytest.approx(CAM.cx + CAM.fx * math.tan(math.radians(yaw_deg)))


def test_an_offset_moves_the_row_end_by_fx_offset_over_length() -> None:
    # 0.4 m left of the centre line: the lane's end lies right, fx * 0.4 / 40 px from cx.
    t = truth(dataclasses.replace(PLAIN, offset_m=0.4), CAM)
    assert t["row_end_u"] == pytest.approx(CAM.cx + CAM.fx * 0.4 / 40.0)
    assert t["vanishing_u"] == pytest.approx(CAM.cx, abs=1e-3)


def test_roll_and_pitch_move_the_row_end_about_the_principal_point() -> None:
    # The row end lies on the optical axis of a centred camera: roll leaves it there; pitching
    # up by p moves it down by fy tan(p).
    rolled = truth(dataclasses.replace(PLAIN, roll_deg=5.0), CAM)
    assert (rolled["row_end_u"], rolled["row_end_v"]) == pytest.approx((CAM.cx, CAM.cy))
    up = truth(dataclasses.replace(PLAIN, pitch_deg=6.0), CAM)
    assert up["row_end_v"] == pytest.approx(CAM.cy + CAM.fy * math.tan(math.radians(6.0)))
    assert up["row_end_u"] == pytest.approx(CAM.cx)


def test_a_row_end_partly_off_image_is_judged_against_its_visible_part() -> None:
    # 5 m row, turned 25 deg left and 0.5 m left of centre: the right wall's end falls right of
    # the image; the target runs from the row end to the centre of the visible opening.
    scene = dataclasses.replace(PLAIN, row_length_m=5.0, yaw_deg=25.0, offset_m=0.5)
    t = truth(scene, CAM)
    left, right = t["opening_u"]
    assert t["opening_cut"] and right > CAM.width
    visible = (left + CAM.width - 0.5) / 2.0  # its centre lies left of the row end here
    assert visible < t["row_end_u"]
    assert t["target_u"] == pytest.approx([visible, t["row_end_u"]])


def test_ray_cast_depths_of_the_ground_a_wall_and_the_row_end() -> None:
    scene = dataclasses.replace(PLAIN, end="building", end_distance_m=3.0, end_size_m=(20.0, 6.0))
    depth = true_depth_m(scene, CAM)
    # The bottom row's centre: the ground, h fy / (v - cy) ahead.
    assert depth[479, 322] == pytest.approx(0.6 * CAM.fy / (479 - CAM.cy))
    # Straight ahead, level: down the lane to the building's face at 40 + 3 m.
    row = round(CAM.cy)
    v_off = (row - CAM.cy) / CAM.fy
    assert depth[row, round(CAM.cx)] == pytest.approx(43.0)
    # Column 40, eye level: the left wall's inner face 1.25 m to the left.
    assert depth[row, 40] == pytest.approx(1.25 * CAM.fx / (CAM.cx - 40))
    assert abs(v_off) < 1e-2


def test_a_hole_lets_the_ray_through_to_the_next_row() -> None:
    # Column 40 at eye level meets the left wall 1.25 m across; cut a hole there and the ray
    # goes on to the next row's inner face, 3 m further across. (A hole shorter than the ray's
    # 0.68 m run through the 0.5 m thick canopy would stop it on the hole's far side.)
    x_hit = 1.25 * CAM.fx / (CAM.cx - 40)
    hole = Box((x_hit - 0.5, 1.2, 0.45), (x_hit + 1.0, 1.8, 0.9))
    short = Box((x_hit - 0.5, 1.2, 0.45), (x_hit + 0.5, 1.8, 0.9))
    tunnel = true_depth_m(dataclasses.replace(PLAIN, holes=(short,)), CAM)
    assert tunnel[round(CAM.cy), 40] == pytest.approx(x_hit + 0.5)
    depth = true_depth_m(dataclasses.replace(PLAIN, holes=(hole,)), CAM)
    row = round(CAM.cy)
    assert depth[row, 40] == pytest.approx(4.25 * CAM.fx / (CAM.cx - 40))


def test_the_sensor_reads_mm_with_no_reading_for_sky_and_beyond_range() -> None:
    scene = dataclasses.replace(PLAIN, noise_k=0.0, range_m=10.0)
    depth, _ = render(scene, CAM)
    assert depth.dtype == np.uint16 and depth.shape == (480, 640)
    assert depth[479, 322] == round(600 * CAM.fy / (479 - CAM.cy))
    assert depth[0, 322] == 0  # the sky, read as nothing
    assert depth[round(CAM.cy), round(CAM.cx)] == 0  # the ground at 40 m: out of range
    far, _ = render(dataclasses.replace(scene, sky="far"), CAM)
    assert 8500 <= far[0, 322] <= 10000


def test_full_washout_keeps_only_fragments_and_is_flagged() -> None:
    scene = dataclasses.replace(PLAIN, washout="full", washout_share=0.05)
    depth, t = render(scene, CAM)
    assert t["washed"]
    assert np.count_nonzero(depth) <= 0.05 * depth.size + 1


def test_an_obstacle_sits_at_its_distance_in_the_path() -> None:
    scene = dataclasses.replace(
        PLAIN, obstacle="box", obstacle_distance_m=0.6, obstacle_size_m=(0.4, 0.5, 0.6)
    )
    depth, t = render(scene, CAM)
    # Its 0.5 m wide face at 0.6 m spans fx 0.5 / 0.6 columns, and (as tall as the camera is
    # high) every row from eye level to the bottom.
    face_px = CAM.fx * 0.5 / 0.6 * (480 - CAM.cy)
    assert t["obstacle"] == {
        "kind": "box",
        "distance_m": pytest.approx(0.6),
        "lateral_m": 0.0,
        "height_m": 0.6,
        "pixels": pytest.approx(face_px, rel=0.01),
    }
    assert abs(int(depth[300, 322]) - 600) <= 5  # its face ahead, below the eye (noise)
    assert path_clear_m(scene, with_obstacle=True) == pytest.approx(0.6, abs=0.011)  # 1 cm steps


def test_path_clearance_is_where_the_heading_meets_the_canopy() -> None:
    assert path_clear_m(PLAIN) == math.inf
    # Turned 20 deg left: the path's left edge (0.3 m out) meets the inner face 1.25 m across.
    yaw = math.radians(20.0)
    want = (1.25 - 0.3 * math.cos(yaw)) / math.sin(yaw)
    got = path_clear_m(dataclasses.replace(PLAIN, yaw_deg=20.0))
    assert got == pytest.approx(want, abs=0.011)


def test_drawn_scenes_are_reproducible_and_cover_the_ranges() -> None:
    a = [draw(np.random.default_rng(5), i) for i in range(2)]
    assert a == [draw(np.random.default_rng(5), i) for i in range(2)]
    rng = np.random.default_rng(1)
    drawn = [draw(rng, i) for i in range(150)]
    h = [s.height_m for s in drawn]
    yaw = [s.yaw_deg for s in drawn]
    assert 0.3 <= min(h) < 0.4 and 1.1 < max(h) <= 1.2
    assert -25 <= min(yaw) < -20 and 20 < max(yaw) <= 25
    assert all(abs(s.offset_m) <= 0.5 and -8 <= s.pitch_deg <= 8 for s in drawn)
    assert all(5 <= s.row_length_m <= 150 and 1.8 <= s.spacing_m <= 3.5 for s in drawn)
    assert {s.end for s in drawn} == set(corridor.END_KINDS)
    assert {s.obstacle for s in drawn} == set(corridor.OBSTACLE_KINDS)
    assert {s.washout for s in drawn} == set(corridor.WASHOUT_KINDS)
    # No drawn robot is already running into the canopy.
    assert all(path_clear_m(s, corridor.CLEAR_AHEAD_M) > corridor.CLEAR_AHEAD_M for s in drawn)


def test_bad_scenes_are_refused_with_the_reason() -> None:
    with pytest.raises(ValueError, match="end 'lake' is not one of"):
        Corridor(end="lake")
    with pytest.raises(ValueError, match="puts the camera in the canopy"):
        Corridor(offset_m=1.2)
