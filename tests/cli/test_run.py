"""``vinenav run``: a RealSense recording through the SDK, the simulator, and the refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from vinenav.cli.main import main
from vinenav.core.camera import CameraConfig, scaled
from vinenav.io.bags import BagFamily, write_frames_bag
from vinenav.io.commands import read_commands_csv

H, W = 48, 64


def corridor(window_x: int) -> np.ndarray:
    """Row end: a far 16 x 12 px box centred on ``window_x`` (d = window_x - 32); see replay's."""
    yy, xx = np.mgrid[0:H, 0:W]
    dx = np.maximum(np.maximum(window_x - 8 - xx, xx - (window_x + 7)), 0)
    dy = np.maximum(np.maximum(24 - yy, yy - 35), 0)
    dist = np.maximum(dx, dy)
    return np.where(dist == 0, 7000, np.maximum(1000, 3400 - 40 * dist)).astype(np.uint16)


RGB = np.full((H, W, 3), 90, np.uint8)


def live(i: int) -> np.ndarray:
    """Frame ``i`` of a live colour stream: never quite the same picture twice (a camera
    re-sending one picture is frozen, and the planner stops)."""
    return np.full((H, W, 3), 90 + i, np.uint8)


def test_realsense_recording_to_stdout(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], paper_law: Path
) -> None:
    pytest.importorskip("pyrealsense2")
    from vinenav.io.realsense import record_synthetic

    rec = tmp_path / "walk.db3"
    # Window 8 px left of the centre: (8/32)^2 = 1/16 -> 0.9375 m/s and +0.0625 rad/s (left).
    record_synthetic(rec, [(corridor(24), RGB), (corridor(24), RGB), (corridor(32), RGB)])
    args = ["run", "--source", "bag", str(rec), "--model", "none", "--config", str(paper_law)]
    assert main(args) == 0
    captured = capsys.readouterr()
    assert captured.out.splitlines() == [
        "stamp,linear,angular,source,reason,d_px",
        "0.000000,0.937500,0.062500,depth,window found,-8.00",
        "0.033333,0.937500,0.062500,depth,window found,-8.00",
        "0.066667,1.000000,0.000000,depth,window found,0.00",
    ]
    assert "3 frames, 0 stops" in captured.err


def test_a_ros_bag_plays_through_rosbags_with_a_frame_limit(
    tmp_path: Path, paper_law: Path
) -> None:
    bag = tmp_path / "rec.bag"
    write_frames_bag(bag, BagFamily.ROS1, [(1.0 + i, corridor(48), live(i)) for i in range(4)])
    csv = tmp_path / "cmds.csv"
    assert (
        main(
            [
                "run",
                "--source",
                "bag",
                str(bag),
                "--frames",
                "2",
                "--csv",
                str(csv),
                "--model",
                "none",
                "--config",
                str(paper_law),
            ]
        )
        == 0
    )
    assert [(r.stamp, r.linear, r.angular) for r in read_commands_csv(csv)] == [
        (1.0, 0.75, -0.25),
        (2.0, 0.75, -0.25),
    ]


def test_refusals(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--source", "webcam", "--model", "none"]) == 1
    assert "ERROR: source 'webcam' is not one of realsense, bag, sim" in capsys.readouterr().err
    assert main(["run", "--source", "bag", "--model", "none"]) == 1
    assert "ERROR: a bag source needs exactly one FILE" in capsys.readouterr().err
    assert main(["run", "--source", "sim", "x.bag", "--model", "none"]) == 1
    assert "ERROR: a sim source takes no file (got x.bag)" in capsys.readouterr().err
    assert main(["run", "--source", "bag", str(tmp_path / "gone.db3"), "--model", "none"]) == 1
    assert "gone.db3: no such bag" in capsys.readouterr().err
    assert main(["run", "--source", "sim", "--frames", "0", "--model", "none"]) == 1
    assert "ERROR: --frames 0 must be positive" in capsys.readouterr().err


def test_no_camera_is_one_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    rs = pytest.importorskip("pyrealsense2")
    if rs.context().query_devices().size() > 0:
        pytest.skip("a RealSense camera is connected")
    assert main(["run", "--source", "realsense", "--model", "none"]) == 1
    assert "ERROR: no RealSense camera found" in capsys.readouterr().err


@pytest.mark.sim
def test_the_simulator_in_closed_loop(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv = tmp_path / "sim.csv"
    args = ["run", "--source", "sim", "--image-scale", "0.1", "--frames", "3", "--csv", str(csv)]
    assert main([*args, "--model", "none", "--seed", "1"]) == 0
    rows = read_commands_csv(csv)
    # 10 Hz control: one command per 0.1 s of simulated time.
    assert [r.stamp for r in rows] == [0.0, 0.1, 0.2]
    assert "3 frames" in capsys.readouterr().err
    assert main([*args, "--model", "none", "--vineyard", "no_such_type"]) == 1
    assert "sim.vineyard: 'no_such_type' is not one of" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("name", "family"),
    [("rec.bag", "ros1"), ("rec.mcap", "mcap"), ("rec.db3", "sqlite3"), ("rec", "sqlite3")],
)
def test_record_writes_the_frames_as_a_bag(tmp_path: Path, name: str, family: str) -> None:
    from vinenav.io.bags import BagFrames, bag_family

    src = tmp_path / "src.bag"
    frames = [(1.0 + i, corridor(24 + 8 * i), RGB) for i in range(3)]
    write_frames_bag(src, BagFamily.ROS1, frames)
    out = tmp_path / name
    csv = tmp_path / "c.csv"
    assert (
        main(
            [
                "run",
                "--source",
                "bag",
                str(src),
                "--record",
                str(out),
                "--csv",
                str(csv),
                "--model",
                "none",
            ]
        )
        == 0
    )
    assert str(bag_family(out)) == family
    # Review finding 13: the path given is the path written (rec.mcap is a file, not a
    # folder holding rec.mcap.mcap); only a name without a bag suffix is a rosbag2 folder.
    assert out.is_file() == (name != "rec")
    if name == "rec":
        assert sorted(p.name for p in out.iterdir()) == ["metadata.yaml", "rec.db3"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["src.bag", "c.csv", name])
    got = list(BagFrames(out))
    assert [f.stamp_s for f in got] == [1.0, 2.0, 3.0]
    assert all(np.array_equal(f.depth, d) for f, (_, d, _) in zip(got, frames, strict=True))
    # CameraInfo beside both images: the source bag had none, so the configured camera's
    # (aligned: colour, Table 4) scaled to the 64 x 48 frames: fx 617.42 / 10.
    colour = scaled(CameraConfig().color, W, H)
    assert all(f.intrinsics == colour for f in got)
    with AnyReader([out]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        infos = [c for c in reader.connections if c.topic.endswith("camera_info")]
        counts = {c.topic: c.msgcount for c in infos}
    assert types["/camera/camera/aligned_depth_to_color/camera_info"].endswith("CameraInfo")
    assert types["/camera/camera/color/camera_info"].endswith("CameraInfo")
    assert set(counts.values()) == {3}


def test_sdk_playback_and_rosbags_replay_agree(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The same RealSense recording through pyrealsense2 (run) and through rosbags (replay)."""
    pytest.importorskip("pyrealsense2")
    from vinenav.io.realsense import record_synthetic

    rec = tmp_path / "rec.db3"
    record_synthetic(rec, [(corridor(x), RGB) for x in (16, 40, 48)])
    csv = tmp_path / "run.csv"
    assert main(["run", "--source", "bag", str(rec), "--csv", str(csv), "--model", "none"]) == 0
    out = tmp_path / "replay"
    assert main(["replay", str(rec), "--out", str(out), "--model", "none", "--no-video"]) == 0
    assert csv.read_text() == (out / "commands.csv").read_text()
    assert [r.d_px for r in read_commands_csv(csv)] == [-16.0, 8.0, 16.0]


def _tree(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


def _bag_args(src: Path, *more: str) -> list[str]:
    return ["run", "--source", "bag", str(src), "--model", "none", *more]


def test_record_never_deletes_an_existing_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Review finding 1: '--record mydata' deleted README and sub/rec1.txt of an existing folder.
    src = tmp_path / "src.bag"
    write_frames_bag(src, BagFamily.ROS1, [(1.0 + i, corridor(24), RGB) for i in range(2)])
    mydata = tmp_path / "mydata"
    (mydata / "sub").mkdir(parents=True)
    (mydata / "sub" / "rec1.txt").write_text("field data")
    (mydata / "README").write_text("more")
    before = _tree(mydata)
    csv = tmp_path / "run.csv"
    assert main(_bag_args(src, "--record", str(mydata), "--csv", str(csv))) == 1
    assert capsys.readouterr().err == f"ERROR: {mydata} exists; pass --overwrite to replace it\n"
    assert _tree(mydata) == before
    assert not csv.exists()  # refused before any work
    (tmp_path / "old.csv").write_text("mine")
    assert main(_bag_args(src, "--csv", str(tmp_path / "old.csv"))) == 1
    assert (tmp_path / "old.csv").read_text() == "mine"
    # With --overwrite the folder is replaced, as a whole, by the recording.
    assert main(_bag_args(src, "--record", str(mydata), "--csv", str(csv), "--overwrite")) == 0
    assert sorted(p.name for p in mydata.iterdir()) == ["metadata.yaml", "mydata.db3"]
    assert len(read_commands_csv(csv)) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mydata", "old.csv", "run.csv", "src.bag"]


@pytest.mark.parametrize("where", ["same", "inside", "around"])
def test_record_never_writes_the_input_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], where: str
) -> None:
    # Review finding 1: 'run --source bag src_rec --record src_rec' destroyed the recording.
    src = tmp_path / "field" / "src_rec"
    write_frames_bag(src, BagFamily.SQLITE3, [(1.0 + i, corridor(24), RGB) for i in range(2)])
    before = _tree(src)
    record = {"same": src, "inside": src / "again.mcap", "around": tmp_path / "field"}[where]
    assert main(_bag_args(src, "--record", str(record), "--overwrite")) == 1
    err = capsys.readouterr().err
    expected = {
        "same": f"ERROR: {src} is the input of this command",
        "inside": f"ERROR: {record} is inside {src}, an input of this command",
        "around": f"ERROR: {record} holds {src}, an input of this command",
    }[where]
    assert err.startswith(expected) and err.count("\n") == 1
    assert _tree(src) == before
