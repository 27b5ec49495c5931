"""Genuine RealSense recordings made without a camera (software device + recorder)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyrealsense2")

from vinenav.errors import DeviceError, FrameError
from vinenav.io.bags import BagFrames  # noqa: E402
from vinenav.io.realsense import RealSenseLive, RealSensePlayback, record_synthetic  # noqa: E402

Frames = Callable[[int], list[tuple[float, np.ndarray, np.ndarray]]]


def test_sdk_playback_gives_every_frame_aligned_in_mm(tmp_path: Path, make_frames: Frames) -> None:
    frames = make_frames(4)
    path = tmp_path / "d435i.db3"
    assert record_synthetic(path, [(d, c) for _, d, c in frames], fps=30) == 4
    src = RealSensePlayback(path)
    assert src.depth_unit_mm == pytest.approx(1.0)
    got = list(src)
    assert len(got) == 4
    # The camera clock starts at 0 and ticks 1/30 s per frame.
    assert [round(f.stamp_s, 4) for f in got] == [0.0, 0.0333, 0.0667, 0.1]
    for f, (_, depth, rgb) in zip(got, frames, strict=True):
        assert np.array_equal(f.depth, depth)
        assert np.array_equal(f.rgb, rgb)


def test_playback_aligns_depth_when_the_cameras_differ(tmp_path: Path, make_frames: Frames) -> None:
    (_, _, rgb) = make_frames(1)[0]
    depth = np.zeros((48, 64), np.uint16)
    depth[10, 20] = 2000
    path = tmp_path / "baseline.db3"
    record_synthetic(path, [(depth, rgb)], fx=100.0, baseline_m=0.04)
    src = RealSensePlayback(path)
    (frame,) = list(src)
    assert src.aligned
    # 4 cm baseline, 2 m away, f = 100 px: the point moves 100 * 0.04 / 2 = 2 px right.
    assert np.argwhere(frame.depth).tolist() == [[10, 22]]
    assert frame.depth[10, 22] == 2000


def test_the_same_recording_reads_through_rosbags_without_the_sdk(
    tmp_path: Path, make_frames: Frames
) -> None:
    frames = make_frames(3)
    path = tmp_path / "d435i.db3"
    record_synthetic(path, [(d, c) for _, d, c in frames], depth_unit_m=0.0001)
    bag = BagFrames(path)
    assert bag.info.realsense
    assert bag.info.depth_topic == "/device_0/sensor_0/Depth_0/image/data"
    assert bag.info.color_topic == "/device_0/sensor_1/Color_0/image/data"
    assert bag.info.depth_unit_mm == pytest.approx(0.1)
    got = list(bag)
    assert [round(f.stamp_s, 4) for f in got] == [0.0, 0.0333, 0.0667]
    # 0.1 mm per count: the 7000-count row end is 700 mm; the farthest corner (40 px from the
    # box: 3400 - 40 * 40 = 1800 counts) 180 mm.
    assert got[0].depth.max() == 700
    assert got[0].depth.min() == 180
    assert np.array_equal(got[2].rgb, frames[2][2])


def test_compressed_recordings_decode_too(tmp_path: Path, make_frames: Frames) -> None:
    frames = make_frames(2)
    path = tmp_path / "compressed.db3"
    record_synthetic(path, [(d, c) for _, d, c in frames], compressed=True)
    bag = BagFrames(path)
    assert bag.info.depth_topic.endswith("/image/data/compressedDepth")
    got = list(bag)
    assert len(got) == 2
    assert np.array_equal(got[1].depth, frames[1][1])
    assert np.array_equal(got[1].rgb, frames[1][2])


def test_recording_refusals(tmp_path: Path, make_frames: Frames) -> None:
    (_, d, c) = make_frames(1)[0]
    with pytest.raises(DeviceError, match=r"the RealSense SDK records .db3 files"):
        record_synthetic(tmp_path / "x.bag", [(d, c)])
    with pytest.raises(DeviceError, match=r"no frames to record"):
        record_synthetic(tmp_path / "x.db3", [])
    with pytest.raises(
        FrameError, match=r"frame 1: depth must be 48x64 uint16 and colour 48x64x3 uint8"
    ):
        record_synthetic(tmp_path / "y.db3", [(d, c), (d.astype(np.float32), c)])


def test_playback_errors_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(DeviceError, match=r"nothing.db3: no such RealSense recording"):
        RealSensePlayback(tmp_path / "nothing.db3")
    (tmp_path / "junk.db3").write_bytes(b"junk")
    with pytest.raises(DeviceError, match=r"junk.db3: not a playable RealSense recording"):
        RealSensePlayback(tmp_path / "junk.db3")


def test_live_without_a_camera_is_a_clear_error() -> None:
    import pyrealsense2 as rs

    if rs.context().query_devices().size() > 0:
        pytest.skip("a RealSense camera is connected")
    with pytest.raises(DeviceError, match=r"no RealSense camera found .* use '--source bag FILE'"):
        RealSenseLive()
