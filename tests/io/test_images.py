"""Image messages to arrays: encodings, byte order, step, compression, and every refusal."""

from __future__ import annotations

from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from vinenav.io.images import (
    ImageError,
    depth_from_compressed,
    depth_from_image,
    rgb_from_compressed,
    rgb_from_image,
)


def msg(encoding: str, arr: np.ndarray, step_pad: int = 0, big: bool = False) -> SimpleNamespace:
    a = arr.astype(arr.dtype.newbyteorder(">" if big else "<"))
    h, w = a.shape[:2]
    rows = a.reshape(h, -1).view(np.uint8)
    rows = np.hstack([rows, np.zeros((h, step_pad), np.uint8)])
    return SimpleNamespace(
        encoding=encoding,
        height=h,
        width=w,
        step=rows.shape[1],
        is_bigendian=int(big),
        data=rows.tobytes(),
    )


def test_16uc1_is_millimetres_as_is() -> None:
    depth = np.array([[0, 1000], [65535, 7]], np.uint16)
    assert depth_from_image(msg("16UC1", depth)).tolist() == [[0, 1000], [65535, 7]]


def test_big_endian_and_padded_rows_decode_the_same() -> None:
    depth = np.array([[258, 1000, 3]], np.uint16)
    out = depth_from_image(msg("mono16", depth, step_pad=2, big=True))
    assert out.tolist() == [[258, 1000, 3]]


def test_depth_units_scale_counts_to_mm() -> None:
    # RealSense depth units of 0.1 mm: 12345 counts are 1234.5 mm, rounded to even 1234.
    out = depth_from_image(msg("16UC1", np.array([[12345, 10]], np.uint16)), depth_unit_mm=0.1)
    assert out.tolist() == [[1234, 1]]


def test_32fc1_metres_become_mm_and_invalid_reads_zero() -> None:
    depth = np.array([[1.5, np.nan, np.inf, -1.0, 0.0012]], np.float32)
    assert depth_from_image(msg("32FC1", depth)).tolist() == [[1500, 0, 0, 0, 1]]


def test_bgr8_and_bgra8_are_swapped_to_rgb() -> None:
    bgr = np.array([[[1, 2, 3], [4, 5, 6]]], np.uint8)
    assert rgb_from_image(msg("bgr8", bgr)).tolist() == [[[3, 2, 1], [6, 5, 4]]]
    bgra = np.array([[[1, 2, 3, 9]]], np.uint8)
    assert rgb_from_image(msg("bgra8", bgra)).tolist() == [[[3, 2, 1]]]
    rgba = np.array([[[1, 2, 3, 9]]], np.uint8)
    assert rgb_from_image(msg("rgba8", rgba)).tolist() == [[[1, 2, 3]]]


@settings(max_examples=25, deadline=None)
@given(arrays(np.uint8, st.tuples(st.integers(1, 5), st.integers(1, 5), st.just(3))))
def test_rgb8_and_bgr8_of_the_same_scene_agree(rgb: np.ndarray) -> None:
    assert np.array_equal(
        rgb_from_image(msg("rgb8", rgb)), rgb_from_image(msg("bgr8", rgb[:, :, ::-1]))
    )


def test_wrong_encodings_are_refused_by_name() -> None:
    with pytest.raises(ImageError, match=r"depth image has encoding 'rgb8'"):
        depth_from_image(msg("rgb8", np.zeros((2, 2, 3), np.uint8)))
    with pytest.raises(ImageError, match=r"colour image has encoding '16UC1'"):
        rgb_from_image(msg("16UC1", np.zeros((2, 2), np.uint16)))
    bad = msg("rgb8", np.zeros((2, 2, 3), np.uint8))
    bad.encoding = "yuv422"
    with pytest.raises(ImageError, match=r"colour image has encoding 'yuv422'"):
        rgb_from_image(bad)


def test_step_and_size_errors_give_the_numbers() -> None:
    m = msg("16UC1", np.zeros((2, 3), np.uint16))
    m.step = 5
    with pytest.raises(
        ImageError, match=r"step 5 is smaller than a 16UC1 row of width 3 \(6 bytes\)"
    ):
        depth_from_image(m)
    m = msg("16UC1", np.zeros((2, 3), np.uint16))
    m.data = m.data[:-1]
    with pytest.raises(ImageError, match=r"data has 11 bytes, expected step\*height = 6\*2 = 12"):
        depth_from_image(m)
    m = msg("16UC1", np.zeros((2, 3), np.uint16))
    m.height = 0
    with pytest.raises(ImageError, match=r"empty image 3x0"):
        depth_from_image(m)


def test_compressed_depth_skips_the_12_byte_header() -> None:
    depth = np.array([[0, 500], [8000, 65535]], np.uint16)
    png = cv2.imencode(".png", depth)[1].tobytes()
    m = SimpleNamespace(format="16UC1; compressedDepth png", data=b"\x00" * 12 + png)
    assert depth_from_compressed(m).tolist() == [[0, 500], [8000, 65535]]
    with pytest.raises(ImageError, match=r"expected '16UC1; compressedDepth png'"):
        depth_from_compressed(SimpleNamespace(format="png", data=png))
    with pytest.raises(ImageError, match=r"only 16-bit depth is supported"):
        depth_from_compressed(SimpleNamespace(format="32FC1; compressedDepth", data=png))
    with pytest.raises(ImageError, match=r"does not decode to a 16-bit"):
        depth_from_compressed(
            SimpleNamespace(format="16UC1; compressedDepth png", data=b"\x00" * 20)
        )


def test_compressed_colour_png_is_returned_as_rgb() -> None:
    rgb = np.array([[[10, 20, 30], [40, 50, 60]]], np.uint8)
    png = cv2.imencode(".png", rgb[:, :, ::-1])[1].tobytes()  # image_transport encodes bgr8
    assert rgb_from_compressed(
        SimpleNamespace(format="rgb8; png compressed bgr8", data=png)
    ).tolist() == [[[10, 20, 30], [40, 50, 60]]]
    png_rgb = cv2.imencode(".png", rgb)[1].tobytes()
    assert rgb_from_compressed(
        SimpleNamespace(format="rgb8; png compressed rgb8", data=png_rgb)
    ).tolist() == [[[10, 20, 30], [40, 50, 60]]]
    with pytest.raises(
        ImageError, match=r"compressed colour image \('jpeg', 3 bytes\) does not decode"
    ):
        rgb_from_compressed(SimpleNamespace(format="jpeg", data=b"abc"))
