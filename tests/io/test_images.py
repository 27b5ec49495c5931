"""The image codec: encodings, byte order, step, compression, the depth policy, every refusal.

Messages are built both as duck-typed objects (what rosbags gives) and as
:class:`ImageFields` (what the ROS nodes copy out); the codec treats them alike.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from hypothesis.extra.numpy import arrays

from vinenav.core.frames import FrameError
from vinenav.core.planner import Planner
from vinenav.core.settings import VinenavConfig
from vinenav.io.images import (
    ImageError,
    ImageFields,
    depth_from_compressed,
    depth_from_image,
    read_depth_png,
    rgb_from_compressed,
    rgb_from_image,
    rgb_to_fields,
)
from vinenav.synthetic.scenes import RowScene, render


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


def fields(encoding: str, h: int, w: int, step: int, data: bytes, big: bool = False) -> ImageFields:
    return ImageFields(encoding, h, w, step, data, big, 12.5, "cam")


def test_16uc1_is_millimetres_as_is() -> None:
    depth = np.array([[0, 1000], [65535, 7]], np.uint16)
    assert depth_from_image(msg("16UC1", depth)).tolist() == [[0, 1000], [65535, 7]]


def test_16uc1_beyond_the_range_is_no_reading() -> None:
    depth = np.array([[0, 8000], [8001, 9000]], np.uint16)
    assert depth_from_image(msg("16UC1", depth), max_depth_mm=8000).tolist() == [[0, 8000], [0, 0]]


def test_16uc1_bytes_little_and_big_endian() -> None:
    # 2 x 2: 1, 258 / 1000, 65535 written byte by byte
    little = bytes([1, 0, 2, 1, 0xE8, 0x03, 0xFF, 0xFF])
    out = depth_from_image(fields("16UC1", 2, 2, 4, little))
    assert out.dtype == np.uint16
    assert out.tolist() == [[1, 258], [1000, 65535]]
    big = bytes([0, 1, 1, 2, 0x03, 0xE8, 0xFF, 0xFF])
    assert depth_from_image(fields("mono16", 2, 2, 4, big, big=True)).tolist() == [
        [1, 258],
        [1000, 65535],
    ]


def test_padded_step_drops_padding() -> None:
    # rows of 2 pixels (4 bytes) + 2 bytes of padding
    data = bytes([5, 0, 6, 0, 0xAA, 0xAA, 7, 0, 8, 0, 0xBB, 0xBB])
    assert depth_from_image(fields("16UC1", 2, 2, 6, data)).tolist() == [[5, 6], [7, 8]]
    depth = np.array([[258, 1000, 3]], np.uint16)
    assert depth_from_image(msg("mono16", depth, step_pad=2, big=True)).tolist() == [[258, 1000, 3]]


def test_decoded_depth_does_not_share_the_message_buffer() -> None:
    data = bytearray([5, 0, 6, 0])
    out = depth_from_image(fields("16UC1", 1, 2, 4, data))
    data[0] = 9
    assert out.tolist() == [[5, 6]]


def test_depth_units_scale_counts_to_mm() -> None:
    # RealSense depth units of 0.1 mm: 12345 counts are 1234.5 mm, rounded to even 1234.
    out = depth_from_image(msg("16UC1", np.array([[12345, 10]], np.uint16)), depth_unit_mm=0.1)
    assert out.tolist() == [[1234, 1]]


def test_32fc1_metres_follow_the_depth_policy() -> None:
    # 1.5 m; 0.4 mm rounds to 0; NaN, inf, negative: no reading; 8 m is the last valid
    # reading; 9 m is beyond the 8 m range: no reading (the ROS node clipped it to 8000 once).
    metres = np.array([[1.5, 0.0004], [np.nan, -1.0], [np.inf, 9.0], [8.0, 0.0012]], "<f4")
    out = depth_from_image(fields("32FC1", 4, 2, 8, metres.tobytes()), max_depth_mm=8000)
    assert out.dtype == np.uint16
    assert out.tolist() == [[1500, 0], [0, 0], [0, 0], [8000, 1]]
    # Without a range (bag replay: the planner applies it), 9 m stays 9000.
    assert depth_from_image(msg("32FC1", metres[2:3])).tolist() == [[0, 9000]]


def test_32fc1_big_endian() -> None:
    metres = np.array([[1.25, 2.5]], ">f4")
    assert depth_from_image(fields("32FC1", 1, 2, 8, metres.tobytes(), big=True)).tolist() == [
        [1250, 2500]
    ]


def test_rgb8_bgr8_rgba8_bgra8_give_rgb() -> None:
    data = bytes([10, 20, 30, 40, 50, 60])
    assert rgb_from_image(fields("rgb8", 1, 2, 6, data)).tolist() == [[[10, 20, 30], [40, 50, 60]]]
    assert rgb_from_image(fields("bgr8", 1, 2, 6, data)).tolist() == [[[30, 20, 10], [60, 50, 40]]]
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


@settings(max_examples=25, deadline=None)
@given(
    hnp.arrays(np.uint16, hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=6)),
    st.integers(0, 5),
)
def test_padding_never_changes_depth(depth: np.ndarray, pad: int) -> None:
    h, w = depth.shape
    rows = np.ascontiguousarray(depth.astype("<u2")).view(np.uint8).reshape(h, w * 2)
    padded = np.concatenate([rows, np.full((h, pad), 0xEE, np.uint8)], axis=1)
    got = depth_from_image(fields("16UC1", h, w, w * 2 + pad, padded.tobytes()))
    np.testing.assert_array_equal(got, depth)


def test_unknown_encodings_are_refused_by_name() -> None:
    with pytest.raises(
        ImageError, match=r"depth image: encoding '8UC1' is not supported \(16UC1, mono16, 32FC1\)"
    ):
        depth_from_image(fields("8UC1", 1, 1, 1, b"\x00"))
    with pytest.raises(ImageError, match=r"depth image: encoding 'rgb8' is not supported"):
        depth_from_image(msg("rgb8", np.zeros((2, 2, 3), np.uint8)))
    with pytest.raises(
        ImageError,
        match=r"colour image: encoding 'mono8' is not supported \(rgb8, bgr8, rgba8, bgra8\)",
    ):
        rgb_from_image(fields("mono8", 1, 1, 1, b"\x00"))
    with pytest.raises(ImageError, match=r"colour image: encoding '16UC1' is not supported"):
        rgb_from_image(msg("16UC1", np.zeros((2, 2), np.uint16)))


def test_step_size_and_empty_errors_give_the_numbers() -> None:
    with pytest.raises(ImageError, match=r"depth image: step 3 is less than width 2 x 2 bytes = 4"):
        depth_from_image(fields("16UC1", 1, 2, 3, b"\x00" * 3))
    with pytest.raises(
        ImageError, match=r"colour image: step 7 is less than width 2 x 4 bytes = 8"
    ):
        rgb_from_image(fields("rgba8", 1, 2, 7, b"\x00" * 7))
    with pytest.raises(
        ImageError, match=r"colour image: 5 bytes of data, expected step 6 x height 1 = 6"
    ):
        rgb_from_image(fields("rgb8", 1, 2, 6, b"\x00" * 5))
    with pytest.raises(ImageError, match=r"depth image: empty \(0x4\)"):
        depth_from_image(fields("16UC1", 4, 0, 0, b""))


def test_compressed_depth_skips_the_12_byte_header() -> None:
    depth = np.array([[0, 500], [8000, 65535]], np.uint16)
    png = cv2.imencode(".png", depth)[1].tobytes()
    m = SimpleNamespace(format="16UC1; compressedDepth png", data=b"\x00" * 12 + png)
    assert depth_from_compressed(m).tolist() == [[0, 500], [8000, 65535]]
    assert depth_from_compressed(m, max_depth_mm=8000).tolist() == [[0, 500], [8000, 0]]
    assert depth_from_compressed(m, depth_unit_mm=0.5).tolist() == [[0, 250], [4000, 32768]]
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


def test_rgb_to_fields_round_trip() -> None:
    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    f = rgb_to_fields(rgb, stamp_s=3.0)
    assert (f.encoding, f.height, f.width, f.step, len(f.data)) == ("rgb8", 2, 3, 9, 18)
    np.testing.assert_array_equal(rgb_from_image(f), rgb)
    with pytest.raises(FrameError, match=r"RGB frame must be H x W x 3, got shape \(2, 3\)"):
        rgb_to_fields(np.zeros((2, 3), np.uint8))


def test_read_depth_png(tmp_path: Path) -> None:
    depth = np.array([[0, 1500], [9000, 7]], np.uint16)
    path = tmp_path / "d.png"
    cv2.imwrite(str(path), depth)
    assert read_depth_png(path).tolist() == [[0, 1500], [9000, 7]]
    with pytest.raises(ImageError, match=rf"{tmp_path / 'x.png'}: no such file"):
        read_depth_png(tmp_path / "x.png")
    (tmp_path / "t.png").write_text("not a picture")
    with pytest.raises(ImageError, match=r"t\.png: not an image OpenCV can read"):
        read_depth_png(tmp_path / "t.png")
    cv2.imwrite(str(tmp_path / "c.png"), np.zeros((2, 2, 3), np.uint8))
    with pytest.raises(
        ImageError, match=r"c\.png: not a 16-bit single-channel depth PNG \(got uint8, 3 channels\)"
    ):
        read_depth_png(tmp_path / "c.png")


def test_16uc1_and_32fc1_of_one_scene_give_the_same_command() -> None:
    # One rendered lane, with readings beyond the 8 m range, holes (NaN in 32FC1, 0 in
    # 16UC1) and zeros: decoded from either encoding, the planner gives the same command.
    cfg = VinenavConfig()
    depth_mm, rgb = render(RowScene(lateral_offset_m=0.3, yaw_deg=8.0), cfg.camera.color, 3)
    mm = depth_mm.copy()
    mm[:60, 200:440] = 9500  # beyond the range (e.g. the sky seen far)
    mm[300:320, :] = 0  # no return
    metres = mm.astype(np.float32) / np.float32(1000.0)
    metres[300:310, :] = np.nan  # the same holes as 32FC1 publishes them
    metres[310:320, :100] = -np.inf
    a = Planner(cfg).plan(depth_from_image(msg("16UC1", mm), 8000), rgb, stamp_s=0.0)
    b = Planner(cfg).plan(depth_from_image(msg("32FC1", metres), 8000), rgb, stamp_s=0.0)
    # also through a codec that does not know the range (bag replay): the planner applies it
    c = Planner(cfg).plan(depth_from_image(msg("32FC1", metres)), rgb, stamp_s=0.0)
    assert a.source.value == "depth" and a.window is not None
    for other in (b, c):
        assert (other.linear_m_s, other.angular_rad_s, other.source, other.reason) == (
            a.linear_m_s,
            a.angular_rad_s,
            a.source,
            a.reason,
        )
        assert other.window == a.window
