from __future__ import annotations

import json
import math

import numpy as np
import pytest

from vinenav.core.types import Command, Source, Window
from vinenav.ros.convert import (
    ImageFields,
    MessageError,
    color_to_rgb,
    depth_to_mm,
    rgb_to_fields,
    split_stamp,
    state_dict,
    state_json,
)

hypothesis = pytest.importorskip("hypothesis")  # not in .venv-ros1: this module runs in .venv
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402


def fields(encoding: str, h: int, w: int, step: int, data: bytes, big: bool = False) -> ImageFields:
    return ImageFields(encoding, h, w, step, data, big, 12.5, "cam")


def test_16uc1_little_endian() -> None:
    # 2 x 2: 1, 258 / 1000, 65535 written byte by byte
    data = bytes([1, 0, 2, 1, 0xE8, 0x03, 0xFF, 0xFF])
    out = depth_to_mm(fields("16UC1", 2, 2, 4, data))
    assert out.dtype == np.uint16
    assert out.tolist() == [[1, 258], [1000, 65535]]


def test_16uc1_big_endian() -> None:
    data = bytes([0, 1, 1, 2, 0x03, 0xE8, 0xFF, 0xFF])
    out = depth_to_mm(fields("mono16", 2, 2, 4, data, big=True))
    assert out.tolist() == [[1, 258], [1000, 65535]]


def test_padded_step_drops_padding() -> None:
    # rows of 2 pixels (4 bytes) + 2 bytes of padding
    data = bytes([5, 0, 6, 0, 0xAA, 0xAA, 7, 0, 8, 0, 0xBB, 0xBB])
    out = depth_to_mm(fields("16UC1", 2, 2, 6, data))
    assert out.tolist() == [[5, 6], [7, 8]]


def test_32fc1_metres_to_millimetres() -> None:
    metres = np.array([[1.5, 0.0004], [np.nan, -1.0], [np.inf, 9.0]], dtype="<f4")
    out = depth_to_mm(fields("32FC1", 3, 2, 8, metres.tobytes()), max_depth_mm=8000)
    # 0.4 mm rounds to 0; NaN, negative and inf read as "no reading"; 9 m clips to the maximum
    assert out.tolist() == [[1500, 0], [0, 0], [0, 8000]]


def test_rgb8_and_bgr8_give_rgb() -> None:
    data = bytes([10, 20, 30, 40, 50, 60])
    assert color_to_rgb(fields("rgb8", 1, 2, 6, data)).tolist() == [[[10, 20, 30], [40, 50, 60]]]
    assert color_to_rgb(fields("bgr8", 1, 2, 6, data)).tolist() == [[[30, 20, 10], [60, 50, 40]]]


@given(
    hnp.arrays(
        np.uint8,
        hnp.array_shapes(min_dims=3, max_dims=3, min_side=1, max_side=6).map(
            lambda s: (s[0], s[1], 3)
        ),
    )
)
def test_bgr8_of_reversed_channels_is_rgb8(rgb: np.ndarray) -> None:
    h, w = rgb.shape[:2]
    bgr_bytes = np.ascontiguousarray(rgb[..., ::-1]).tobytes()
    got = color_to_rgb(fields("bgr8", h, w, w * 3, bgr_bytes))
    np.testing.assert_array_equal(got, rgb)


@given(
    hnp.arrays(np.uint16, hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=6)),
    st.integers(0, 5),
)
def test_padding_never_changes_depth(depth: np.ndarray, pad: int) -> None:
    h, w = depth.shape
    rows = np.ascontiguousarray(depth.astype("<u2")).view(np.uint8).reshape(h, w * 2)
    padded = np.concatenate([rows, np.full((h, pad), 0xEE, np.uint8)], axis=1)
    got = depth_to_mm(fields("16UC1", h, w, w * 2 + pad, padded.tobytes()))
    np.testing.assert_array_equal(got, depth)


def test_unknown_depth_encoding() -> None:
    with pytest.raises(MessageError, match=r"depth image: encoding '8UC1' is not supported"):
        depth_to_mm(fields("8UC1", 1, 1, 1, b"\x00"))


def test_unknown_colour_encoding() -> None:
    with pytest.raises(
        MessageError, match=r"colour image: encoding 'mono8' is not supported \(rgb8, bgr8\)"
    ):
        color_to_rgb(fields("mono8", 1, 1, 1, b"\x00"))


def test_step_too_small() -> None:
    with pytest.raises(
        MessageError, match=r"depth image: step 3 is less than width 2 x 2 bytes = 4"
    ):
        depth_to_mm(fields("16UC1", 1, 2, 3, b"\x00" * 3))


def test_data_size_mismatch() -> None:
    with pytest.raises(
        MessageError, match=r"colour image: 5 bytes of data, expected step 6 x height 1 = 6"
    ):
        color_to_rgb(fields("rgb8", 1, 2, 6, b"\x00" * 5))


def test_empty_image() -> None:
    with pytest.raises(MessageError, match=r"depth image: empty \(0x4\)"):
        depth_to_mm(fields("16UC1", 4, 0, 0, b""))


def test_rgb_to_fields_round_trip() -> None:
    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    f = rgb_to_fields(rgb, stamp_s=3.0)
    assert (f.encoding, f.height, f.width, f.step, len(f.data)) == ("rgb8", 2, 3, 9, 18)
    np.testing.assert_array_equal(color_to_rgb(f), rgb)
    with pytest.raises(ValueError, match=r"expected H x W x 3 uint8"):
        rgb_to_fields(np.zeros((2, 3), np.uint8))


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
    }


def test_state_probabilities_by_label_and_nan_is_null() -> None:
    cmd = Command(
        0.3, -0.5, Source.CNN, "cnn left 0.70", d_px=math.nan, probabilities=(0.7, 0.2, 0.1)
    )
    state = state_dict(cmd, None)
    assert state["probabilities"] == {"left": 0.7, "center": 0.2, "right": 0.1}
    assert state["d_px"] is None
    assert '"d_px": null' in state_json(cmd, None)
