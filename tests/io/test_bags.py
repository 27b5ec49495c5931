"""Bags of all three families, written here with rosbags and read back as frames."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from vinenav.core.camera import Intrinsics
from vinenav.core.types import Command, Source
from vinenav.errors import OutputError
from vinenav.io.bags import (
    BagError,
    BagFamily,
    BagFrames,
    BagWriter,
    bag_family,
    commands_bag_path,
    image_message,
    info_topics_for,
    read_commands_bag,
    typestore,
    write_commands_bag,
    write_frames_bag,
)

Frames = Callable[[int], list[tuple[float, np.ndarray, np.ndarray]]]
CASES = [
    (BagFamily.ROS1, "rec.bag", False, "rgb8"),
    (BagFamily.SQLITE3, "rec_sqlite", False, "bgr8"),
    (BagFamily.MCAP, "rec_mcap", True, "rgb8"),
]


@pytest.mark.parametrize(("family", "name", "compressed", "encoding"), CASES)
def test_frames_come_back_exactly_and_in_order(
    tmp_path: Path,
    make_frames: Frames,
    family: BagFamily,
    name: str,
    compressed: bool,
    encoding: str,
) -> None:
    frames = make_frames(3)
    path = tmp_path / name
    assert (
        write_frames_bag(path, family, frames, color_encoding=encoding, compressed=compressed) == 3
    )
    assert bag_family(path) is family
    bag = BagFrames(path)
    assert bag.info.depth_topic == "/camera/camera/aligned_depth_to_color/image_raw"
    assert bag.info.color_topic == "/camera/camera/color/image_raw"
    assert not bag.info.realsense
    got = list(bag)
    assert [round(f.stamp_s, 6) for f in got] == [100.0, 100.033333, 100.066667]
    for f, (_, depth, rgb) in zip(got, frames, strict=True):
        assert f.ok
        assert np.array_equal(f.depth, depth)
        assert np.array_equal(f.rgb, rgb)
    assert bag.pairer.stats.pairs == 3


def test_topics_are_found_by_encoding_and_aligned_depth_is_preferred(
    tmp_path: Path, make_frames: Frames
) -> None:
    path = tmp_path / "many.bag"
    frames = make_frames(1)
    with BagWriter(path, BagFamily.ROS1) as w:
        t, depth, rgb = frames[0]
        w.write(
            "/cam/depth/image_rect_raw",
            image_message(w.ts, BagFamily.ROS1, depth + 1, "16UC1", t),
            t,
        )
        w.write(
            "/cam/aligned_depth_to_color/image_raw",
            image_message(w.ts, BagFamily.ROS1, depth, "16UC1", t),
            t,
        )
        w.write("/cam/infra1", image_message(w.ts, BagFamily.ROS1, rgb[:, :, 0], "mono8", t), t)
        w.write("/cam/image", image_message(w.ts, BagFamily.ROS1, rgb, "rgb8", t), t)
    bag = BagFrames(path)
    assert (bag.info.depth_topic, bag.info.color_topic) == (
        "/cam/aligned_depth_to_color/image_raw",
        "/cam/image",
    )
    assert bag.info.image_topics["/cam/infra1"] == "mono8"
    (frame,) = list(bag)
    assert np.array_equal(frame.depth, depth)
    explicit = BagFrames(path, depth_topic="/cam/depth/image_rect_raw")
    assert np.array_equal(next(iter(explicit)).depth, depth + 1)


def test_wrong_topics_and_files_are_named(tmp_path: Path, make_frames: Frames) -> None:
    path = tmp_path / "rec.bag"
    write_frames_bag(path, BagFamily.ROS1, make_frames(1))
    with pytest.raises(
        BagError, match=r"rec.bag: no image topic '/nope' \(image topics: /camera/camera/aligned"
    ):
        BagFrames(path, depth_topic="/nope")
    with pytest.raises(
        BagError, match=r"topic '/camera/camera/color/image_raw' is not a depth image \[rgb8\]"
    ):
        BagFrames(path, depth_topic="/camera/camera/color/image_raw")
    with pytest.raises(BagError, match=r"missing.bag: no such bag"):
        BagFrames(tmp_path / "missing.bag")
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(BagError, match=r"notes.txt: not a bag \(expected a .bag, .db3 or .mcap"):
        BagFrames(tmp_path / "notes.txt")
    (tmp_path / "folder").mkdir()
    with pytest.raises(
        BagError, match=r"folder: a directory but not a rosbag2 recording \(no metadata.yaml\)"
    ):
        BagFrames(tmp_path / "folder")
    (tmp_path / "junk.bag").write_bytes(b"not a bag at all")
    with pytest.raises(
        BagError, match=r"junk.bag: cannot read bag \(AnyReaderError: File magic is invalid.\)"
    ):
        BagFrames(tmp_path / "junk.bag")


def test_a_bag_without_depth_says_which_image_topics_it_has(
    tmp_path: Path, make_frames: Frames
) -> None:
    path = tmp_path / "colour_only"
    t, _, rgb = make_frames(1)[0]
    with BagWriter(path, BagFamily.SQLITE3) as w:
        w.write("/image", image_message(w.ts, BagFamily.SQLITE3, rgb, "rgb8", t), t)
    with pytest.raises(
        BagError, match=r"colour_only: no depth image topic found \(image topics: /image \[rgb8\]\)"
    ):
        BagFrames(path)


def test_undecodable_and_mismatched_messages_become_frames_with_reasons(
    tmp_path: Path, make_frames: Frames
) -> None:
    path = tmp_path / "faults.bag"
    (t0, depth, rgb), (t1, _, _) = make_frames(2)
    with BagWriter(path, BagFamily.ROS1) as w:
        good = image_message(w.ts, BagFamily.ROS1, depth, "16UC1", t0)
        w.write("/depth", good, t0)
        w.write("/color", image_message(w.ts, BagFamily.ROS1, rgb, "rgb8", t0), t0)
        bad = image_message(w.ts, BagFamily.ROS1, depth, "16UC1", t1)
        bad.step = 10  # shorter than a row of 64 pixels
        w.write("/depth", bad, t1)
        w.write("/color", image_message(w.ts, BagFamily.ROS1, rgb, "rgb8", t1), t1)
    got = list(BagFrames(path))
    assert got[0].ok
    assert got[1].error == "depth image: step 10 is less than width 64 x 2 bytes = 128"


def test_a_frame_out_of_order_is_a_stop_reason(tmp_path: Path, make_frames: Frames) -> None:
    path = tmp_path / "jumbled.bag"
    (t0, d, c), (t1, _, _) = make_frames(2)
    with BagWriter(path, BagFamily.ROS1) as w:
        # Recorded (bag time 1..4) in the order t1, t0: the header stamps go backwards.
        for i, t in enumerate((t1, t0)):
            w.write("/d", image_message(w.ts, BagFamily.ROS1, d, "16UC1", t), 1.0 + 2 * i)
            w.write("/c", image_message(w.ts, BagFamily.ROS1, c, "rgb8", t), 2.0 + 2 * i)
    bag = BagFrames(path)
    got = list(bag)
    assert got[0].ok and got[0].stamp_s == pytest.approx(t1)  # ns resolution in the bag
    # the ROS node's reasons, word for word (one pairer, policy "fault")
    assert [f.error for f in got[1:]] == [
        "depth frame out of order: stamp 100.000000 s is not after the previous 100.033333 s",
        "color frame out of order: stamp 100.000000 s is not after the previous 100.033333 s",
    ]
    assert bag.pairer.stats.out_of_order == 2


def test_realsense_style_ros1_bag_uses_metadata_stamps_and_depth_units(
    tmp_path: Path, make_frames: Frames
) -> None:
    # The layout older RealSense SDKs (rs-record, ROS 1 bags) write.
    path = tmp_path / "d435i.bag"
    frames = make_frames(2)
    ts = typestore(BagFamily.ROS1)
    string = ts.types["std_msgs/msg/String"]
    with BagWriter(path, BagFamily.ROS1) as w:
        w.write("/device_0/sensor_0/option/Depth_Units/value", string(data="0.000100"), 0.0)
        for i, (_t, depth, rgb) in enumerate(frames):
            wall = 5000.0 + 0.5 * i  # recording time, unrelated to the camera's clock
            cam_ms = 33.0 * i
            dmsg = image_message(w.ts, BagFamily.ROS1, depth, "mono16", wall)
            w.write("/device_0/sensor_0/Depth_0/image/data", dmsg, wall)
            w.write(
                "/device_0/sensor_0/Depth_0/image/metadata",
                string(data=f"Frame number={i};timestamp={cam_ms}"),
                wall,
            )
            cmsg = image_message(w.ts, BagFamily.ROS1, rgb, "rgb8", wall + 0.001)
            w.write("/device_0/sensor_1/Color_0/image/data", cmsg, wall + 0.001)
            w.write(
                "/device_0/sensor_1/Color_0/image/metadata",
                string(data=f"timestamp={cam_ms + 1}"),
                wall + 0.001,
            )
    bag = BagFrames(path)
    assert bag.info.realsense
    assert bag.info.depth_unit_mm == pytest.approx(0.1)
    got = list(bag)
    assert [round(f.stamp_s, 6) for f in got] == [0.0, 0.033]
    # 0.1 mm per count: the 7000-count row end reads 700 mm; the farthest corner (40 px from
    # the box: 3400 - 40 * 40 = 1800 counts) 180 mm.
    assert (got[0].depth.max(), got[0].depth.min()) == (700, 180)


@pytest.mark.parametrize("family", list(BagFamily))
def test_commands_round_trip_as_twist_stamped(tmp_path: Path, family: BagFamily) -> None:
    cmds = [
        (10.25, Command(0.75, -0.25, Source.DEPTH, "window found", 16.0)),
        (10.5, Command.stop("obstacle")),
    ]
    path = commands_bag_path(tmp_path, family)
    assert path.name == ("commands.bag" if family is BagFamily.ROS1 else "commands")
    assert write_commands_bag(path, family, cmds) == 2
    assert bag_family(path) is family
    assert read_commands_bag(path) == [(10.25, 0.75, -0.25), (10.5, 0.0, 0.0)]
    # An existing bag is replaced only when asked, and then as a whole.
    with pytest.raises(OutputError, match=r"commands(\.bag)? exists; pass --overwrite"):
        write_commands_bag(path, family, cmds[:1])
    assert read_commands_bag(path) == [(10.25, 0.75, -0.25), (10.5, 0.0, 0.0)]
    write_commands_bag(path, family, cmds[:1], overwrite=True)
    assert read_commands_bag(path) == [(10.25, 0.75, -0.25)]
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # no temporaries left
    with pytest.raises(BagError, match=r"no topic /other"):
        read_commands_bag(path, topic="/other")


@pytest.mark.parametrize(("family", "name", "compressed", "encoding"), CASES)
def test_camera_info_beside_the_images_travels_with_the_frames(
    tmp_path: Path,
    make_frames: Frames,
    family: BagFamily,
    name: str,
    compressed: bool,
    encoding: str,
    caplog: pytest.LogCaptureFixture,
) -> None:
    frames = make_frames(2)
    h, w = frames[0][1].shape
    intr = Intrinsics(width=w * 2, height=h * 2, fx=100.0, fy=101.0, cx=w - 0.5, cy=h + 0.5)
    path = tmp_path / name
    write_frames_bag(
        path, family, frames, color_encoding=encoding, compressed=compressed, depth_info=intr
    )
    reader = BagFrames(path)
    # Written at the image's size: the recorder scales the given intrinsics (halved here).
    half = Intrinsics(width=w, height=h, fx=50.0, fy=50.5, cx=(w - 0.5) / 2, cy=(h + 0.5) / 2)
    assert reader.info.intrinsics == half
    assert reader.info.info_topic == "/camera/camera/aligned_depth_to_color/camera_info"
    assert [f.intrinsics for f in reader] == [half, half]
    # Without CameraInfo: None on the frames, and a warning that says what the planner uses.
    bare = tmp_path / f"bare_{name}"
    write_frames_bag(bare, family, frames, color_encoding=encoding, compressed=compressed)
    with caplog.at_level("WARNING", logger="vinenav.io.bags"):
        reader = BagFrames(bare)
    assert reader.info.intrinsics is None
    assert all(f.intrinsics is None for f in reader)
    assert (
        "no /camera/camera/aligned_depth_to_color/camera_info topic; the planner uses the "
        "configured intrinsics" in caplog.text
    )


def test_camera_info_topic_names() -> None:
    assert info_topics_for("/cam/aligned_depth_to_color/image_raw") == (
        "/cam/aligned_depth_to_color/camera_info",
    )
    assert info_topics_for("/cam/depth/image_raw/compressedDepth") == ("/cam/depth/camera_info",)
    assert info_topics_for("/device_0/sensor_0/Depth_0/image/data") == (
        "/device_0/sensor_0/Depth_0/image/camera_info",
        "/device_0/sensor_0/Depth_0/info/camera_info",
    )
