"""``vinenav replay`` over bags written here: ROS 1, rosbag2 (sqlite3, mcap), RealSense."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from vinenav.cli.main import main
from vinenav.io.bags import BagFamily, read_commands_bag, write_frames_bag
from vinenav.io.commands import read_commands_csv

H, W = 48, 64


def corridor(window_x: int) -> np.ndarray:
    """A lane whose row end is a 16 x 12 px far box centred on ``window_x``, the depth falling
    off gently around it (so the detector's window is the box: d = window_x - 32)."""
    yy, xx = np.mgrid[0:H, 0:W]
    dx = np.maximum(np.maximum(window_x - 8 - xx, xx - (window_x + 7)), 0)
    dy = np.maximum(np.maximum(24 - yy, yy - 35), 0)
    dist = np.maximum(dx, dy)
    return np.where(dist == 0, 7000, np.maximum(1000, 3400 - 40 * dist)).astype(np.uint16)


def frames(n: int) -> list[tuple[float, np.ndarray, np.ndarray]]:
    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[..., 1] = 120
    return [(50.0 + i * 0.1, corridor(48 if i % 2 == 0 else 16), rgb) for i in range(n)]


@pytest.mark.parametrize(
    ("family", "name", "bag_out"),
    [
        (BagFamily.ROS1, "run.bag", "commands.bag"),
        (BagFamily.SQLITE3, "run2", "commands"),
        (BagFamily.MCAP, "run3", "commands"),
    ],
)
def test_replay_writes_commands_as_bag_csv_and_video(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    family: BagFamily,
    name: str,
    bag_out: str,
    paper_law: Path,
) -> None:
    bag = tmp_path / name
    write_frames_bag(bag, family, frames(3))
    out = tmp_path / "out"
    args = ["replay", str(bag), "--out", str(out), "--model", "none", "--config", str(paper_law)]
    assert main(args) == 0
    assert f"{family} bag" in capsys.readouterr().out
    # d = +16 px of a 64-px frame: (16/32)^2 = 0.25 -> 0.75 m/s, -0.25 rad/s (right); then mirrored.
    rows = read_commands_csv(out / "commands.csv")
    assert [(r.stamp, r.linear, r.angular, r.source, r.d_px) for r in rows] == [
        (50.0, 0.75, -0.25, "depth", 16.0),
        (50.1, 0.75, 0.25, "depth", -16.0),
        (50.2, 0.75, -0.25, "depth", 16.0),
    ]
    assert read_commands_bag(out / bag_out) == [
        (50.0, 0.75, -0.25),
        (50.1, 0.75, 0.25),
        (50.2, 0.75, -0.25),
    ]
    assert int(cv2.VideoCapture(str(out / "overlay.mp4")).get(cv2.CAP_PROP_FRAME_COUNT)) == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["family"] == str(family)
    assert (summary["frames"], summary["stops"], summary["sources"]) == (3, 0, {"depth": 3})


def test_faulty_frames_become_stops_with_reasons(tmp_path: Path) -> None:
    from vinenav.io.bags import BagWriter, image_message

    bag = tmp_path / "faults.bag"
    (t0, d, c), (t1, _, _), (t2, _, _) = frames(3)
    with BagWriter(bag, BagFamily.ROS1) as w:
        w.write("/d", image_message(w.ts, BagFamily.ROS1, d, "16UC1", t0), t0)
        w.write("/c", image_message(w.ts, BagFamily.ROS1, c[:10], "rgb8", t0), t0)  # other size
        w.write("/d", image_message(w.ts, BagFamily.ROS1, d.astype(np.uint8), "mono8", t1), t1)
        w.write("/d", image_message(w.ts, BagFamily.ROS1, np.ones_like(d) * 500, "16UC1", t2), t2)
        w.write("/c", image_message(w.ts, BagFamily.ROS1, c, "rgb8", t2), t2)
    out = tmp_path / "out"
    assert (
        main(
            [
                "replay",
                str(bag),
                "--out",
                str(out),
                "--model",
                "none",
                "--depth-topic",
                "/d",
                "--no-video",
            ]
        )
        == 0
    )
    rows = read_commands_csv(out / "commands.csv")
    assert [(r.stamp, r.linear, r.angular, r.reason) for r in rows] == [
        (50.0, 0.0, 0.0, "bad frame: RGB frame (10 x 64) and depth frame (48 x 64) differ in size"),
        (
            50.1,
            0.0,
            0.0,
            "depth image: encoding 'mono8' is not supported (16UC1, mono16, 32FC1)",
        ),
        (50.2, 0.0, 0.0, "obstacle"),  # everything 0.5 m away: nearer than the 0.8 m obstacle limit
    ]
    assert not (out / "overlay.mp4").exists()


def test_a_realsense_recording_replays(tmp_path: Path, paper_law: Path) -> None:
    pytest.importorskip("pyrealsense2")
    from vinenav.io.realsense import record_synthetic

    rec = tmp_path / "d435i.db3"
    record_synthetic(rec, [(d, c) for _, d, c in frames(2)])
    out = tmp_path / "out"
    args = ["replay", str(rec), "--out", str(out), "--model", "none", "--config", str(paper_law)]
    assert main(args) == 0
    rows = read_commands_csv(out / "commands.csv")
    # The camera clock: frame n at n/30 s.
    assert [(round(r.stamp, 4), r.angular) for r in rows] == [(0.0, -0.25), (0.0333, 0.25)]
    assert read_commands_bag(out / "commands")[1][2] == 0.25
    assert json.loads((out / "summary.json").read_text())["realsense"] is True


def test_errors_name_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(tmp_path / "none.bag"), "--model", "none"]) == 1
    assert f"ERROR: {tmp_path / 'none.bag'}: no such bag" in capsys.readouterr().err
    (tmp_path / "x.txt").write_text("x")
    assert main(["replay", str(tmp_path / "x.txt"), "--model", "none"]) == 1
    assert "x.txt: not a bag" in capsys.readouterr().err
    bag = tmp_path / "ok.bag"
    write_frames_bag(bag, BagFamily.ROS1, frames(1))
    assert main(["replay", str(bag), "--model", "none", "--tolerance-ms", "-1"]) == 1
    assert "ERROR: --tolerance-ms -1.0 must be >= 0" in capsys.readouterr().err
    assert main(["replay", str(bag), "--model", "none", "--color-topic", "/x"]) == 1
    assert "ok.bag: no image topic '/x'" in capsys.readouterr().err


def test_a_missing_model_replays_as_the_robot_would_stop(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The factory's default policy: the robot stays stopped with the reason, frame by frame."""
    bag = tmp_path / "ok.bag"
    write_frames_bag(bag, BagFamily.ROS1, frames(2))
    gone = tmp_path / "gone.onnx"
    out = tmp_path / "out"
    assert main(["replay", str(bag), "--out", str(out), "--no-video", "--model", str(gone)]) == 0
    reason = f"model '{gone}' unavailable: {gone}: model file not found"
    assert f"ERROR vinenav.factory: {reason}: the robot stays stopped" in capsys.readouterr().err
    rows = read_commands_csv(out / "commands.csv")
    assert [(r.linear, r.angular, r.source, r.reason) for r in rows] == [
        (0.0, 0.0, "stop", reason)
    ] * 2


@pytest.mark.sim
def test_a_simulator_sequence_steers_back_toward_the_row(tmp_path: Path) -> None:
    """Frames of the MuJoCo vineyard with the camera yawed 12 deg to the left (REP 103): the
    row end is right of the centre, so every replayed command has d > 0 and turns right."""
    from vinenav.sim.config import SimConfig
    from vinenav.sim.wrappers import make_env

    env = make_env(SimConfig(image_scale=0.25, start_offset_m=0.0))
    obs, info = env.reset(seed=3, options={"pose": (2.0, 0.0, math.radians(12.0))})
    recorded = []
    from vinenav.core.types import Command, Source

    for i in range(3):
        recorded.append((float(info["time_s"]), obs["depth"], obs["rgb"]))
        obs, _, _, _, info = env.step(Command(0.3, 0.0, Source.DEPTH, "straight"))
        assert info["heading_error_rad"] > 0, i
    env.close()
    bag = tmp_path / "sim"
    write_frames_bag(bag, BagFamily.MCAP, recorded)
    out = tmp_path / "out"
    assert main(["replay", str(bag), "--out", str(out), "--model", "none"]) == 0
    rows = read_commands_csv(out / "commands.csv")
    assert [r.stamp for r in rows] == [0.0, 0.1, 0.2]
    assert all(
        r.source == "depth" and r.d_px is not None and r.d_px > 0 and r.angular < 0 for r in rows
    )


def channel_model(path: Path) -> Path:
    """A real (tiny) ONNX classifier: logits = 10 x the mean of each colour channel, so a red
    frame is 'left', a green one 'center', a blue one 'right' (softmax of [10, 0, 0]: 0.99991)."""
    import onnx
    from onnx import TensorProto, helper

    w = helper.make_tensor("w", TensorProto.FLOAT, [3, 3], (10.0 * np.eye(3)).ravel().tolist())
    axes = helper.make_tensor("axes", TensorProto.INT64, [2], [2, 3])
    graph = helper.make_graph(
        [
            helper.make_node("ReduceMean", ["input", "axes"], ["m"], keepdims=0),
            helper.make_node("MatMul", ["m", "w"], ["logits"]),
        ],
        "channels",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, 8, 8])],
        [helper.make_tensor_value_info("logits", TensorProto.FLOAT, [1, 3])],
        initializer=[w, axes],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)])
    model.ir_version = 9
    onnx.save(model, path)
    sidecar = {
        "labels": ["left", "center", "right"],
        "input_size": [8, 8],
        "mean": [0, 0, 0],
        "std": [1, 1, 1],
    }
    path.with_suffix(".json").write_text(json.dumps(sidecar))
    return path


def test_without_depth_the_onnx_backup_steers(tmp_path: Path) -> None:
    pytest.importorskip("onnxruntime")
    model = channel_model(tmp_path / "channels.onnx")
    no_depth = np.zeros((H, W), np.uint16)  # no valid depth: the depth layer gives up
    red, blue = np.zeros((H, W, 3), np.uint8), np.zeros((H, W, 3), np.uint8)
    red[..., 0], blue[..., 2] = 255, 255
    bag = tmp_path / "dark.bag"
    # 0.1 s apart, as a camera sends them (1 s would be a watchdog stop between the two)
    write_frames_bag(bag, BagFamily.ROS1, [(1.0, no_depth, red), (1.1, no_depth, blue)])
    out = tmp_path / "out"
    assert main(["replay", str(bag), "--out", str(out), "--model", str(model), "--no-video"]) == 0
    rows = read_commands_csv(out / "commands.csv")
    # The discrete controller's defaults: left -> (0.3, -0.5) (turn right), right -> (0.3, 0.5).
    assert [(r.linear, r.angular, r.source) for r in rows] == [
        (0.3, -0.5, "cnn"),
        (0.3, 0.5, "cnn"),
    ]
    assert rows[0].reason == "no valid depth; cnn left 1.00"


def _tree(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


def test_replay_never_deletes_an_existing_commands_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Review finding 1: 'replay --out D' deleted D/commands/notes.txt and D/commands/sub/.
    bag = tmp_path / "rec"
    write_frames_bag(bag, BagFamily.MCAP, frames(2))
    out = tmp_path / "out"
    (out / "commands" / "sub").mkdir(parents=True)
    (out / "commands" / "notes.txt").write_text("notes")
    before = _tree(out)
    args = ["replay", str(bag), "--out", str(out), "--model", "none", "--no-video"]
    assert main(args) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {out / 'commands'} exists; pass --overwrite to replace it\n"
    )
    assert _tree(out) == before  # nothing written, nothing removed
    assert main([*args, "--overwrite"]) == 0
    assert [(t, v) for t, v, _ in read_commands_bag(out / "commands")] == [
        (50.0, 0.75),
        (50.1, 0.75),
    ]
    assert sorted(p.name for p in out.iterdir()) == ["commands", "commands.csv", "summary.json"]


@pytest.mark.parametrize("overwrite", [False, True])
def test_replay_never_writes_its_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], overwrite: bool
) -> None:
    # Review finding 1: 'replay field/commands.bag --out field' overwrote the input bag.
    field = tmp_path / "field"
    field.mkdir()
    bag = field / "commands.bag"
    write_frames_bag(bag, BagFamily.ROS1, frames(2))
    before = bag.read_bytes()
    args = ["replay", str(bag), "--out", str(field), "--model", "none", "--no-video"]
    assert main(args + (["--overwrite"] if overwrite else [])) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {bag} is the input of this command; write the output elsewhere\n"
    )
    assert bag.read_bytes() == before
    assert sorted(p.name for p in field.iterdir()) == ["commands.bag"]
    # A rosbag2 folder as the input: outputs inside it are refused too.
    rec = tmp_path / "rec"
    write_frames_bag(rec, BagFamily.SQLITE3, frames(2))
    assert main(["replay", str(rec), "--out", str(rec), "--model", "none", "--no-video"]) == 1
    assert f"is inside {rec}, an input of this command" in capsys.readouterr().err


@pytest.mark.parametrize("fps", ["0", "-5", "nan", "inf"])
def test_a_bad_fps_is_refused_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], fps: str
) -> None:
    bag = tmp_path / "rec.bag"
    write_frames_bag(bag, BagFamily.ROS1, frames(1))
    out = tmp_path / "out"
    assert main(["replay", str(bag), "--out", str(out), "--model", "none", "--fps", fps]) == 1
    assert capsys.readouterr().err == (
        f"ERROR: --fps {float(fps)} must be > 0 and finite (or pass --no-video)\n"
    )
    assert not out.exists()  # no partial commands.csv


def _corrupt_colour_message(bag: Path, index: int) -> None:
    """Bit rot in one colour message's ``encoding`` string: its 4-byte length field (CDR and
    ROS 1 both put a little-endian uint32 in front of the text) becomes 0x7fffffff, so the
    message can no longer be deserialised. The rest of the file is left as it is."""
    storage = bag if bag.is_file() else next(p for p in bag.iterdir() if p.suffix != ".yaml")
    data = bytearray(storage.read_bytes())
    at = [i for i in range(len(data) - 4) if data[i : i + 4] == b"rgb8"][index]
    data[at - 4 : at] = b"\xff\xff\xff\x7f"
    storage.write_bytes(bytes(data))


@pytest.mark.parametrize(
    ("family", "name"),
    [(BagFamily.MCAP, "rec.mcap"), (BagFamily.ROS1, "rec.bag"), (BagFamily.SQLITE3, "rec")],
)
def test_an_undeserialisable_message_is_a_counted_stop(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], family: BagFamily, name: str
) -> None:
    # Review finding 5: one such message ended the replay (10 of 30 frames, no summary).
    bag = tmp_path / name
    write_frames_bag(bag, family, frames(6))
    _corrupt_colour_message(bag, 2)
    out = tmp_path / "out"
    assert main(["replay", str(bag), "--out", str(out), "--model", "none", "--no-video"]) == 0
    reason = "color message on /camera/camera/color/image_raw cannot be deserialised"
    assert f"WARNING: 1 x {reason} (skipped, a stop each)" in capsys.readouterr().err
    rows = read_commands_csv(out / "commands.csv")
    # Frames 0, 1, 3, 4, 5 pair and drive; the lost colour message is one stop at its log
    # time (50.2 s); frame 2's depth never pairs.
    assert [(r.stamp, r.source, r.reason) for r in rows if r.source == "stop"] == [
        (50.2, "stop", reason)
    ]
    assert [round(r.stamp, 6) for r in rows if r.source == "depth"] == [
        50.0,
        50.1,
        50.3,
        50.4,
        50.5,
    ]
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["frames"], summary["stops"]) == (6, 1)
    assert summary["skipped_messages"] == {reason: 1}
    assert summary["complete"] is True
    assert (
        len(read_commands_bag(out / ("commands.bag" if family is BagFamily.ROS1 else "commands")))
        == 6
    )


@pytest.mark.parametrize("name", ["rec.mcap", "rec.bag", "rec.db3"])
def test_a_cut_recording_is_named_with_a_way_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    bag = tmp_path / name
    write_frames_bag(
        bag,
        {".mcap": BagFamily.MCAP, ".bag": BagFamily.ROS1}.get(bag.suffix, BagFamily.SQLITE3),
        frames(4),
    )
    data = bag.read_bytes()
    bag.write_bytes(data[: len(data) // 2])
    out = tmp_path / "out"
    assert main(["replay", str(bag), "--out", str(out), "--model", "none", "--no-video"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"ERROR: {bag}: cannot read bag (") and err.count("\n") == 1
    hint = {".mcap": "'mcap recover'", ".bag": "'rosbag reindex'", ".db3": "'.recover'"}
    assert hint[bag.suffix] in err
    assert not out.exists()


def test_an_mcap_cut_short_replays_its_complete_chunks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # rosbags' writer closes a chunk once it passes 1 MiB: 100 frames of 48 x 64 (about 15 kB
    # each) make a complete first chunk and a second one that the cut at 90 % leaves partial.
    bag = tmp_path / "rec.mcap"
    recorded = frames(100)
    write_frames_bag(bag, BagFamily.MCAP, recorded)
    data = bag.read_bytes()
    bag.write_bytes(data[: int(len(data) * 0.9)])
    out = tmp_path / "out"
    assert main(["replay", str(bag), "--out", str(out), "--model", "none", "--no-video"]) == 0
    err = capsys.readouterr().err
    assert f"WARNING: {bag}: cut short (File end magic is invalid.); replayed the " in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and "the rest is lost" in summary["note"]
    rows = read_commands_csv(out / "commands.csv")
    assert 0 < len(rows) < 100
    # What came back is the recording's beginning, in order, every frame driving.
    assert [round(r.stamp, 6) for r in rows] == [round(t, 6) for t, _, _ in recorded[: len(rows)]]
    assert {r.source for r in rows} == {"depth"}
