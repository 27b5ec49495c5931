"""Fault injection into ``vinenav replay`` on real bags (written by vinenav.io.bags, read back
by rosbags, the planner with the real ONNX Runtime where a model is used): each fault must give
a stop with its reason within one frame or the watchdog period, and the replay must drive again
once the fault is gone.

The recordings are 25 Hz (frames 0.04 s apart, from t = 100 s; each message's receive time is
its stamp unless a test says otherwise), so no expected time falls on a bound. The replay runs
the node's watchdog (``ros.watchdog_timeout_s`` 0.5 s, checked every ``ros.watchdog_period_s``
0.1 s from the first message) on the receive clock. The same faults through a running node:
tests/ros/test_faults.py and tests/ros/test_node.py.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from vinenav.cli.main import main
from vinenav.core.camera import Intrinsics
from vinenav.io.bags import BagFamily
from vinenav.io.bags.family import typestore
from vinenav.io.bags.messages import image_message
from vinenav.io.bags.writer import BagWriter
from vinenav.io.commands import CommandRow, read_commands_csv
from vinenav.synthetic.scenes import RowScene, render

DEPTH, COLOR = "/camera/depth/image_rect_raw", "/camera/color/image_raw"
INTR = Intrinsics(width=160, height=120, fx=96.8, fy=96.8, cx=80.0, cy=60.0)
DT = 0.04
MODELS = Path(__file__).resolve().parents[2] / "src/vinenav/assets/models"


def stamp(i: int) -> float:
    return 100.0 + DT * i


@dataclass(frozen=True)
class Msg:
    topic: str
    array: np.ndarray
    encoding: str
    stamp_s: float
    received_s: float | None = None  # None: the stamp


def scene() -> tuple[np.ndarray, np.ndarray]:
    """A lane with its row end off the centre: the depth layer drives."""
    return render(RowScene(yaw_deg=15.0), INTR, seed=0)


def live(rgb: np.ndarray, i: int) -> np.ndarray:
    """A live camera's pixel noise: the lowest bit of every byte follows the frame number's
    parity, so consecutive frames differ (the frozen-camera check must not fire)."""
    return rgb ^ np.uint8(i % 2)


def pair(i: int, depth: np.ndarray | None = None, rgb: np.ndarray | None = None) -> list[Msg]:
    d, c = scene()
    d = d if depth is None else depth
    c = live(c, i) if rgb is None else rgb
    return [Msg(DEPTH, d, "16UC1", stamp(i)), Msg(COLOR, c, "rgb8", stamp(i))]


def depth_only(i: int) -> list[Msg]:
    return pair(i)[:1]


def write_bag(path: Path, messages: list[Msg]) -> Path:
    """``messages`` as an mcap recording, in their order, logged at their receive times."""
    ts = typestore(BagFamily.MCAP)
    with BagWriter(path, BagFamily.MCAP) as w:
        for n, m in enumerate(messages):
            msg = image_message(ts, BagFamily.MCAP, m.array, m.encoding, m.stamp_s, seq=n)
            w.write(m.topic, msg, m.stamp_s if m.received_s is None else m.received_s)
    return path


def replay(
    tmp_path: Path, messages: list[Msg], *extra: str, model: str = "none"
) -> list[CommandRow]:
    """Record ``messages``, replay them, return the command rows (the summary is checked to be
    written and complete every time)."""
    bag, out = write_bag(tmp_path / "rec", messages), tmp_path / "out"
    argv = ["replay", str(bag), "--out", str(out), "--no-video", "--model", model, *extra]
    assert main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is True
    rows = read_commands_csv(out / "commands.csv")
    assert summary["frames"] == len(rows)
    return rows


def sources(rows: list[CommandRow]) -> list[str]:
    return [r.source for r in rows]


def test_the_camera_stops_a_watchdog_stop_within_the_watchdog_period(tmp_path: Path) -> None:
    # frames 0..4 (the last at 100.16 s), nothing until frame 30 (101.20 s)
    messages = [m for i in range(5) for m in pair(i)] + [m for i in range(30, 33) for m in pair(i)]
    rows = replay(tmp_path, messages)
    assert sources(rows) == ["depth"] * 5 + ["stop"] + ["depth"] * 3
    stop = rows[5]
    # too old from 100.66 s on; the first check after that is at 100.0 + 7 x 0.1 s
    assert stop.stamp == pytest.approx(100.7)
    assert stop.reason == "watchdog: newest depth frame is 0.54 s old (timeout 0.50 s)"
    assert (stop.linear, stop.angular) == (0.0, 0.0)
    assert stop.stamp - (stamp(4) + 0.5) <= 0.1  # within the watchdog period


def test_a_long_burst_of_dropped_colour_frames_stops(tmp_path: Path) -> None:
    # colour frames 5..29 lost (1 s), depth goes on at 25 Hz
    messages = [m for i in range(5) for m in pair(i)]
    messages += [m for i in range(5, 30) for m in depth_only(i)]
    messages += [m for i in range(30, 33) for m in pair(i)]
    rows = replay(tmp_path, messages)
    assert sources(rows) == ["depth"] * 5 + ["stop"] + ["depth"] * 3
    assert rows[5].stamp == pytest.approx(100.7)
    assert rows[5].reason == "watchdog: newest color frame is 0.54 s old (timeout 0.50 s)"


def test_a_short_burst_of_dropped_colour_frames_only_loses_those_frames(tmp_path: Path) -> None:
    # colour frames 5..7 lost (0.12 s, under the watchdog's 0.5 s): no command for them
    messages = [m for i in range(5) for m in pair(i)]
    messages += [m for i in range(5, 8) for m in depth_only(i)]
    messages += [m for i in range(8, 12) for m in pair(i)]
    rows = replay(tmp_path, messages)
    assert sources(rows) == ["depth"] * 9
    assert [round(r.stamp, 2) for r in rows] == [
        round(stamp(i), 2) for i in (*range(5), *range(8, 12))
    ]


def test_out_of_order_stamps_stop_on_the_frame(tmp_path: Path) -> None:
    # frame 3 comes with frame 1's stamps (a driver restarted), received in its place
    messages = [m for i in range(3) for m in pair(i)]
    messages += [Msg(m.topic, m.array, m.encoding, stamp(1), received_s=stamp(3)) for m in pair(3)]
    messages += [m for i in range(4, 7) for m in pair(i)]
    rows = replay(tmp_path, messages)
    assert sources(rows) == ["depth"] * 3 + ["stop", "stop"] + ["depth"] * 3
    assert [r.reason for r in rows[3:5]] == [
        f"{s} frame out of order: stamp 100.040000 s is not after the previous 100.080000 s"
        for s in ("depth", "color")
    ]


def test_wrong_encodings_stop_on_the_frame(tmp_path: Path) -> None:
    d, c = scene()
    messages = [m for i in range(2) for m in pair(i)]
    messages += [pair(2)[0], Msg(COLOR, np.ascontiguousarray(c[:, :, 1]), "mono8", stamp(2))]
    messages += pair(3)
    messages += [Msg(DEPTH, (d // 256).astype(np.uint8), "8UC1", stamp(4)), pair(4)[1]]
    messages += [m for i in range(5, 7) for m in pair(i)]
    rows = replay(tmp_path, messages)
    assert sources(rows) == ["depth", "depth", "stop", "depth", "stop", "depth", "depth"]
    assert rows[2].reason.startswith("colour image: encoding 'mono8' is not supported")
    assert rows[4].reason.startswith("depth image: encoding '8UC1' is not supported")
    assert [round(r.stamp, 2) for r in rows] == [round(stamp(i), 2) for i in range(7)]


def test_a_frozen_camera_stops_within_one_frame_of_planner_max_frozen_s(tmp_path: Path) -> None:
    d, c = scene()
    # frames 0..2 live, then the camera re-sends one picture with fresh stamps (from 100.12 s)
    messages = [m for i in range(3) for m in pair(i)]
    frozen = live(c, 1)  # not frame 2's picture (live(c, 2) is c itself)
    messages += [m for i in range(3, 20) for m in pair(i, d, frozen)]
    rows = replay(tmp_path, messages)
    # the same picture for 12 x 0.04 = 0.48 s drives; for 0.52 s (frame 16) it stops
    assert sources(rows) == ["depth"] * 16 + ["stop"] * 4
    assert rows[16].reason == "frozen camera: the same frame for 0.52 s (planner.max_frozen_s 0.5)"


@pytest.mark.parametrize("damage", ["removed", "cut in half", "another graph"])
def test_a_removed_or_replaced_model_stops_from_the_first_frame(
    tmp_path: Path, damage: str
) -> None:
    """A replay loads its model before the first frame (the robot runtime's start-up), so a
    model removed or replaced before that gives a stop with the reason on every frame, and the
    replay still ends with its commands and summary."""
    model = tmp_path / "m" / "model.onnx"
    model.parent.mkdir()
    shutil.copy(MODELS / "default.onnx", model)
    shutil.copy(MODELS / "default.json", model.with_suffix(".json"))
    if damage == "removed":
        model.unlink()
        expected = f"model '{model}' unavailable: {model}: model file not found"
    elif damage == "cut in half":
        model.write_bytes(model.read_bytes()[: model.stat().st_size // 2])
        expected = f"model '{model}' unavailable: {model}: not a loadable ONNX model ("
    else:  # a whole ONNX graph, not the one exported: the sidecar's sha256 says so
        import onnx

        graph = onnx.load(str(model))
        graph.doc_string = "edited"
        onnx.save(graph, str(model))
        expected = f"model '{model}' unavailable: {model}: sha256 "
    rows = replay(tmp_path, [m for i in range(4) for m in pair(i)], model=str(model))
    assert sources(rows) == ["stop"] * 4
    assert all(r.reason.startswith(expected) for r in rows), rows[0].reason


def test_the_watchdog_follows_the_config(tmp_path: Path) -> None:
    """ros.watchdog_timeout_s from --config: with 2 s the 1 s gap of the first test is none."""
    cfg = tmp_path / "vinenav.yaml"
    cfg.write_text("ros:\n  watchdog_timeout_s: 2.0\n")
    # (frame 31 on: frame 30's picture would be frame 4's, and with no watchdog stop between
    # them to reset the planner, the frozen-camera check would see one picture for 1.04 s)
    messages = [m for i in range(5) for m in pair(i)] + [m for i in range(31, 34) for m in pair(i)]
    rows = replay(tmp_path, messages, "--config", str(cfg))
    assert sources(rows) == ["depth"] * 8


def test_the_pairing_tolerance_is_the_configs_unless_the_flag_gives_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """One source of truth: ``ros.pair_slop_s`` (as on the node), which ``--tolerance-ms``
    overrides. Colour stamps here are 30 ms after their depth's."""
    d, c = scene()
    messages = []
    for i in range(4):
        messages += [Msg(DEPTH, d, "16UC1", 100.0 + 0.1 * i)]
        messages += [Msg(COLOR, live(c, i), "rgb8", 100.03 + 0.1 * i)]
    bag = write_bag(tmp_path / "rec", messages)

    def run(name: str, *extra: str) -> int:
        argv = ["replay", str(bag), "--out", str(tmp_path / name), "--no-video"]
        return main([*argv, "--model", "none", *extra])

    # the default: 20 ms, as the node pairs
    assert run("default") == 1
    assert capsys.readouterr().err.endswith(f"ERROR: {bag}: no depth/colour pairs within 20 ms\n")
    cfg = tmp_path / "vinenav.yaml"
    cfg.write_text("ros:\n  pair_slop_s: 0.05\n")
    assert run("config", "--config", str(cfg)) == 0
    assert len(read_commands_csv(tmp_path / "config" / "commands.csv")) == 4
    # the flag wins over the file
    assert run("flag", "--config", str(cfg), "--tolerance-ms", "10") == 1
    assert capsys.readouterr().err.endswith(f"ERROR: {bag}: no depth/colour pairs within 10 ms\n")
