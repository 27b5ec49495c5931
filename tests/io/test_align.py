"""Depth-to-colour alignment, against hand-worked projections."""

from __future__ import annotations

import numpy as np
import pytest

from vinenav.io.align import Pinhole, align_depth_to_color

CAM = Pinhole(8, 6, 100.0, 100.0, 4.0, 3.0)


def test_identical_cameras_give_the_same_depth() -> None:
    depth = np.arange(1, 49, dtype=np.uint16).reshape(6, 8) * 100
    out = align_depth_to_color(depth, CAM, CAM, np.eye(3), np.zeros(3))
    assert np.array_equal(out, depth)


def test_a_sideways_baseline_shifts_by_f_times_b_over_z() -> None:
    # A point 2 m away seen from a camera 4 cm to its left: shift = 100 px * 0.04 m / 2 m = 2 px.
    depth = np.zeros((6, 8), np.uint16)
    depth[3, 4] = 2000
    out = align_depth_to_color(depth, CAM, CAM, np.eye(3), np.array([0.04, 0.0, 0.0]))
    assert np.argwhere(out).tolist() == [[3, 6]]
    assert out[3, 6] == 2000


def test_the_nearest_point_wins_and_holes_stay_zero() -> None:
    depth = np.zeros((6, 8), np.uint16)
    depth[3, 4] = 2000  # projects to column 6 (shift 2 px)
    depth[3, 5] = 1000  # 1 m: column 5 + 100*0.04/1 = 9 -> outside the 8-px frame
    depth[3, 2] = 500  # 0.5 m: column 2 + 8 = 10 -> outside too
    depth[3, 3] = 1333  # 1.333 m: column 3 + 3 = 6, nearer than the 2 m point
    out = align_depth_to_color(depth, CAM, CAM, np.eye(3), np.array([0.04, 0.0, 0.0]))
    assert np.argwhere(out).tolist() == [[3, 6]]
    assert out[3, 6] == 1333


def test_a_different_colour_resolution_rescales() -> None:
    color = Pinhole(16, 12, 200.0, 200.0, 8.0, 6.0)
    depth = np.zeros((6, 8), np.uint16)
    depth[4, 6] = (
        3000  # (6-4)/100 -> x/z = 0.02 -> colour u = 200*0.02 + 8 = 12; v: 1/100*200+6 = 8
    )
    out = align_depth_to_color(depth, CAM, color, np.eye(3), np.zeros(3))
    assert np.argwhere(out).tolist() == [[8, 12]]


def test_a_depth_frame_of_the_wrong_size_is_refused() -> None:
    with pytest.raises(ValueError, match=r"depth is \(2, 2\), the depth camera 6x8"):
        align_depth_to_color(np.zeros((2, 2), np.uint16), CAM, CAM, np.eye(3), np.zeros(3))
