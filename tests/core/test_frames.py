"""The one depth policy and the frame checks (docs/CONTRACTS.md, "Depth frames")."""

from __future__ import annotations

import datetime
from dataclasses import dataclass
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from vinenav.core.frames import (
    DEFAULT_MAX_FRAME_PIXELS,
    FrameError,
    check_depth,
    check_frame_size,
    check_rgb,
    depth_mm,
    stamp_seconds,
)


def test_uint16_millimetres() -> None:
    # 0: no reading; 1 .. 8000: as they are; 8001 and 65535: beyond the 8 m range.
    depth = np.array([[0, 1, 7999], [8000, 8001, 65535]], np.uint16)
    assert depth_mm(depth, 8000).tolist() == [[0, 1, 7999], [8000, 0, 0]]


def test_uint16_within_the_range_is_returned_without_a_copy() -> None:
    depth = np.array([[0, 500], [8000, 3]], np.uint16)
    assert depth_mm(depth, 8000) is depth
    assert depth_mm(depth, 65535) is depth


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_float_metres(dtype: type[np.floating]) -> None:
    # 1.5 m = 1500 mm; 0.0004 m rounds to 0 mm; 0.0006 m to 1 mm; 7.9994 m to 7999 mm;
    # 8.0 m = 8000 mm, the last valid reading; 8.0006 m rounds to 8001 mm, beyond;
    # 9 m beyond; NaN, +inf, -inf, 0 and -1 m: no reading.
    metres = np.array(
        [
            [1.5, 0.0004, 0.0006, 7.9994, 8.0, 8.0006],
            [9.0, np.nan, np.inf, -np.inf, 0.0, -1.0],
        ],
        dtype,
    )
    out = depth_mm(metres, 8000)
    assert out.dtype == np.uint16
    assert out.tolist() == [[1500, 0, 1, 7999, 8000, 0], [0, 0, 0, 0, 0, 0]]


def test_units_other_than_mm() -> None:
    # RealSense depth units of 0.1 mm: 12345 counts = 1234.5 mm, rounded to even 1234;
    # 100000 counts of 0.1 mm cannot exist in uint16, 65535 of 2 mm = 131 m: beyond.
    counts = np.array([[12345, 10, 65535]], np.uint16)
    assert depth_mm(counts, 65535, unit_mm=0.1).tolist() == [[1234, 1, 6554]]
    assert depth_mm(counts, 65535, unit_mm=2.0).tolist() == [[24690, 20, 0]]


def test_huge_float_readings_do_not_overflow() -> None:
    # 3e38 m x 1000 overflows float32 to inf: still beyond the range, and no warning.
    metres = np.array([[3.0e38, -3.0e38], [1.0e300, 2.0]], np.float64)
    assert depth_mm(metres, 65535).tolist() == [[0, 0], [0, 2000]]
    metres32 = np.array([[3.0e38, -3.0e38], [1.0e30, 2.0]], np.float32)
    assert depth_mm(metres32, 65535).tolist() == [[0, 0], [0, 2000]]


def test_single_channel_third_axis_is_viewed_as_h_x_w() -> None:
    depth = np.array([[[1], [2]], [[3], [9000]]], np.uint16)
    assert depth_mm(depth, 8000).tolist() == [[1, 2], [3, 0]]


@pytest.mark.parametrize(
    ("depth", "kwargs", "message"),
    [
        ([[1, 2], [3, 4]], {}, "depth frame must be a numpy array, got list"),
        (np.zeros((2, 2), np.int32), {}, "must be uint16 millimetres or float metres, got int32"),
        (np.zeros((2, 2, 3), np.uint16), {}, r"must be H x W, got shape \(2, 2, 3\)"),
        (np.zeros(4, np.uint16), {}, r"must be H x W, got shape \(4,\)"),
        (np.zeros((0, 4), np.uint16), {}, "depth frame is too small: 0 x 4"),
        (np.zeros((1, 4), np.uint16), {"min_size": 2}, "depth frame is too small: 1 x 4"),
        (
            np.zeros((2, 2), np.float32),
            {"dtypes": (np.uint16,)},
            "depth frame must be uint16 millimetres, got float32",
        ),
    ],
)
def test_check_depth_refuses(depth: object, kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(FrameError, match=message):
        check_depth(depth, **kwargs)  # type: ignore[arg-type]


def test_depth_mm_checks_the_frame_and_the_range() -> None:
    with pytest.raises(FrameError, match="depth frame must be a numpy array, got list"):
        depth_mm([[1.0]], 8000)
    with pytest.raises(ValueError, match=r"max_depth_mm must be in \(0, 65535\], got 0"):
        depth_mm(np.zeros((2, 2), np.uint16), 0)


@pytest.mark.parametrize(
    ("rgb", "shape", "message"),
    [
        ([[0]], None, "RGB frame must be a numpy array, got list"),
        (np.zeros((2, 2, 3), np.float32), None, "RGB frame must be uint8, got float32"),
        (np.zeros((2, 2), np.uint8), None, r"RGB frame must be H x W x 3, got shape \(2, 2\)"),
        (
            np.zeros((2, 2, 4), np.uint8),
            None,
            r"RGB frame must be H x W x 3, got shape \(2, 2, 4\)",
        ),
        (
            np.zeros((0, 2, 3), np.uint8),
            None,
            r"RGB frame must be H x W x 3, got shape \(0, 2, 3\)",
        ),
        (
            np.zeros((2, 3, 3), np.uint8),
            (4, 6),
            r"RGB frame \(2 x 3\) and depth frame \(4 x 6\) differ in size",
        ),
    ],
)
def test_check_rgb_refuses(rgb: object, shape: tuple[int, int] | None, message: str) -> None:
    with pytest.raises(FrameError, match=message):
        check_rgb(rgb, shape)


def test_check_rgb_passes_a_good_frame() -> None:
    rgb = np.zeros((4, 6, 3), np.uint8)
    assert check_rgb(rgb, (4, 6)) is rgb


readings_mm = hnp.arrays(
    np.uint16, hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=8)
)


@settings(max_examples=60, deadline=None)
@given(readings_mm, st.integers(1, 65535))
def test_metres_and_millimetres_of_the_same_readings_agree(
    mm: np.ndarray, max_depth_mm: int
) -> None:
    expected = np.where(mm <= max_depth_mm, mm, 0)
    out = depth_mm(mm, max_depth_mm)
    assert out.dtype == np.uint16
    np.testing.assert_array_equal(out, expected)
    for dtype in (np.float32, np.float64):
        metres = mm.astype(dtype) / dtype(1000.0)
        np.testing.assert_array_equal(depth_mm(metres, max_depth_mm), expected)


@settings(max_examples=60, deadline=None)
@given(
    hnp.arrays(
        st.sampled_from([np.float32, np.float64]),
        hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=8),
        elements={"allow_nan": True, "allow_infinity": True, "allow_subnormal": False},
    ),
    st.integers(1, 65535),
)
def test_any_float_input_gives_no_reading_or_a_valid_one(
    metres: np.ndarray, max_depth_mm: int
) -> None:
    out = depth_mm(metres, max_depth_mm)
    assert out.dtype == np.uint16 and out.shape == metres.shape
    assert np.all((out == 0) | ((out > 0) & (out <= max_depth_mm)))
    # Idempotent: the planner's own depth passes unchanged.
    np.testing.assert_array_equal(depth_mm(out, max_depth_mm), out)


# -- frame limits (reliability review findings 10 and 12) --------------------------------


@pytest.mark.parametrize(
    ("shape", "message"),
    [
        ((2, 20000), r"too small: 2 x 20000 \(each side needs at least 16 px\)"),
        ((20000, 2), r"too small: 20000 x 2"),
        ((12, 12), r"too small: 12 x 12"),
        ((16, 65), r"16 x 65 is too narrow: the longer side is more than 4 times the shorter"),
        ((100, 401), r"100 x 401 is too narrow"),
        ((17000, 17000), r"too large: 17000 x 17000 \(each side at most 16384 px\)"),
        (
            (10000, 10000),
            r"too large: 10000 x 10000 = 100000000 pixels, above planner\.max_frame_pixels "
            r"\(12582912\)",
        ),
    ],
)
def test_frames_beyond_the_limits_are_refused(shape: tuple[int, int], message: str) -> None:
    with pytest.raises(FrameError, match=message):
        check_frame_size(shape, DEFAULT_MAX_FRAME_PIXELS)


@pytest.mark.parametrize(
    "shape", [(16, 16), (16, 64), (64, 16), (48, 64), (120, 160), (480, 640), (3072, 4096)]
)
def test_frames_within_the_limits_pass(shape: tuple[int, int]) -> None:
    check_frame_size(shape, DEFAULT_MAX_FRAME_PIXELS)  # 3072 x 4096 is exactly the default


def test_the_pixel_limit_is_the_given_one() -> None:
    check_frame_size((480, 640), 480 * 640)
    with pytest.raises(FrameError, match=r"481 x 640 = 307840 pixels, above .* \(307200\)"):
        check_frame_size((481, 640), 480 * 640)


# -- stamps (finding 4) ------------------------------------------------------------------


@dataclass
class Ros2Time:  # builtin_interfaces/Time's fields
    sec: int
    nanosec: int


@dataclass
class Ros1Time:  # rospy.Time / genpy's fields
    secs: int
    nsecs: int


@dataclass
class RclpyTime:  # rclpy.time.Time keeps integer nanoseconds
    nanoseconds: int


@dataclass
class Header:
    stamp: object


@pytest.mark.parametrize(
    ("stamp", "seconds"),
    [
        (12, 12.0),
        (12.5, 12.5),
        (-5.0, -5.0),
        (np.float32(0.25), 0.25),
        (np.int64(7), 7.0),
        (np.array(3.5), 3.5),
        (np.array([4.0]), 4.0),
        (Decimal("1.25"), 1.25),
        (Fraction(3, 4), 0.75),
        ("12.5", 12.5),
        (" 2 ", 2.0),
        (np.datetime64(1_500_000_000, "s"), 1_500_000_000.0),
        (np.datetime64(2_500_000_000, "ns"), 2.5),
        (datetime.datetime(2024, 1, 1, tzinfo=datetime.timezone.utc), 1704067200.0),
        (Ros2Time(5, 250_000_000), 5.25),
        (Ros1Time(6, 500_000_000), 6.5),
        (RclpyTime(7_125_000_000), 7.125),
        (Header(Ros2Time(8, 0)), 8.0),
    ],
)
def test_stamps_in_every_form_a_way_in_hands_over(stamp: object, seconds: float) -> None:
    assert stamp_seconds(stamp) == pytest.approx(seconds, abs=1e-9)


@pytest.mark.parametrize(
    ("stamp", "message"),
    [
        (np.nan, r"stamp nan is not a finite time"),
        (np.inf, r"stamp inf is not a finite time"),
        ("nan", r"stamp 'nan' is not a finite time"),
        ("abc", r"stamp 'abc' is not a time in seconds"),
        (np.array([1.0, 2.0]), r"stamp array\(\[1\., 2\.\]\) is not a time in seconds"),
        (np.array(["1"]), r"is not a time in seconds"),
        (object(), r"stamp <object object at .*> is not a time in seconds"),
        (1j, r"stamp 1j is not a time in seconds"),
        (True, r"stamp True is not a time in seconds"),
        (np.datetime64("NaT"), r"stamp .*NaT.* is not a time in seconds"),
        (Ros2Time(5, "x"), r"is not a time in seconds"),  # type: ignore[arg-type]
        (10**400, r"is not a time in seconds"),
        (Header(Header(Header(Header(1.0)))), r"is not a time in seconds"),
    ],
)
def test_what_is_not_a_time_is_a_frame_error(stamp: object, message: str) -> None:
    with pytest.raises(FrameError, match=message):
        stamp_seconds(stamp)


def test_a_long_stamp_is_shortened_in_the_message() -> None:
    with pytest.raises(FrameError) as info:
        stamp_seconds("x" * 500)
    assert len(str(info.value)) < 100 and "..." in str(info.value)
