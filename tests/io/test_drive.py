"""The shared loop, the CSV log and the overlay video, with the real planner."""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest

from vinenav.core.planner import Planner
from vinenav.core.settings import LaneConfig, VinenavConfig
from vinenav.core.types import Command, Source
from vinenav.io.commands import CSV_COLUMNS, CommandLog, read_commands_csv
from vinenav.io.drive import drive
from vinenav.io.sources import Frame
from vinenav.io.video import OverlayVideo

Frames = Callable[[int], list[tuple[float, np.ndarray, np.ndarray]]]


def test_the_corridor_frames_steer_by_the_parabolic_law(make_frames: Frames) -> None:
    # Window 16 px right of the centre of a 64-px frame: (16/32)^2 = 0.25, so
    # linear = 1 - 0.25 = 0.75 m/s and angular = -0.25 rad/s (turn right); mirrored on the left.
    frames = [Frame(t, d, c) for t, d, c in make_frames(2)]
    seen: list[Command] = []
    paper = VinenavConfig(lane=LaneConfig(gain_rad_s_per_m=0.0))  # the law alone
    stats = drive(frames, Planner(paper), lambda f, c: seen.append(c))
    assert [(c.d_px, c.linear_m_s, c.angular_rad_s) for c in seen] == [
        (16.0, 0.75, -0.25),
        (-16.0, 0.75, 0.25),
    ]
    assert stats.frames == 2 and stats.stops == 0 and stats.sources == {"depth": 2}


def test_bad_frames_stop_with_their_reason_and_the_loop_goes_on(make_frames: Frames) -> None:
    (t, d, c) = make_frames(1)[0]
    frames = [
        Frame(t, None, None, error="depth message on /d: step 10 is too small"),
        Frame(t + 0.1, d, c[:10]),  # colour of another size
        Frame(t + 0.2, d, c),
    ]
    seen: list[Command] = []
    stats = drive(frames, Planner(VinenavConfig()), lambda f, cmd: seen.append(cmd))
    assert seen[0].is_stop and seen[0].reason == "depth message on /d: step 10 is too small"
    assert seen[1].is_stop and seen[1].reason == (
        "bad frame: RGB frame (10 x 64) and depth frame (48 x 64) differ in size"
    )
    assert seen[2].source is Source.DEPTH
    assert stats.stops == 2 and stats.stop_reasons[seen[0].reason] == 1


def test_max_frames_and_feedback() -> None:
    class Loop:
        def __init__(self) -> None:
            self.got: list[Command] = []

        def __iter__(self):  # type: ignore[no-untyped-def]
            for i in range(10):
                yield Frame(float(i), None, None, error="camera stopped")

        def feedback(self, command: Command) -> None:
            self.got.append(command)

    src = Loop()
    stats = drive(src, Planner(VinenavConfig()), lambda f, c: None, max_frames=3)
    assert stats.frames == 3
    assert [c.reason for c in src.got] == ["camera stopped"] * 3


def test_the_override_goes_back_to_the_source_and_until_ends_the_loop() -> None:
    class Loop:
        def __init__(self) -> None:
            self.got: list[Command] = []

        def __iter__(self):  # type: ignore[no-untyped-def]
            for i in range(10):
                yield Frame(float(i), None, None, error="camera stopped")

        def feedback(self, command: Command) -> None:
            self.got.append(command)

    src, seen = Loop(), []

    def perturb(frame: Frame, cmd: Command) -> Command:
        return Command(0.1, 0.0, Source.STOP, f"turn at {frame.stamp_s:g} s")

    stats = drive(
        src,
        Planner(VinenavConfig()),
        lambda f, c: seen.append(c),
        override=perturb,
        until=lambda: len(seen) >= 2,
    )
    assert stats.frames == 2 and stats.stops == 2  # the planner's commands are counted
    assert [c.reason for c in seen] == ["camera stopped"] * 2
    assert [c.reason for c in src.got] == ["turn at 0 s", "turn at 1 s"]


def test_csv_rows_read_back(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "commands.csv"
    with CommandLog(path) as log:
        log.write(1.5, Command(0.75, -0.25, Source.DEPTH, "window found", 16.0))
        log.write(2.0, Command.stop("obstacle", Source.OBSTACLE))
    rows = read_commands_csv(path)
    assert [(r.stamp, r.linear, r.angular, r.source, r.reason, r.d_px) for r in rows] == [
        (1.5, 0.75, -0.25, "depth", "window found", 16.0),
        (2.0, 0.0, 0.0, "obstacle", "obstacle", None),
    ]
    buf = io.StringIO()
    CommandLog(buf).write(0.0, Command.stop("x"))
    assert buf.getvalue().splitlines() == [
        ",".join(CSV_COLUMNS),
        "0.000000,0.000000,0.000000,stop,x,",
    ]
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match=r"bad.csv: columns \['a', 'b'\] are not stamp, linear"):
        read_commands_csv(tmp_path / "bad.csv")
    (tmp_path / "bad2.csv").write_text(",".join(CSV_COLUMNS) + "\nx,0,0,stop,r,\n")
    with pytest.raises(ValueError, match=r"bad2.csv:2: could not convert string to float: 'x'"):
        read_commands_csv(tmp_path / "bad2.csv")


def test_overlay_video_has_one_frame_per_command(tmp_path: Path, make_frames: Frames) -> None:
    video = OverlayVideo(tmp_path / "overlay.mp4", fps=10)
    video.add(None, None, Command.stop("no image yet"))  # nothing to show: skipped
    for _t, d, c in make_frames(3):
        video.add(c, d, Command(0.75, -0.25, Source.DEPTH, "window found", 16.0))
    video.add(None, None, Command.stop("camera stopped"))  # a black frame keeps the timeline
    video.close()
    cap = cv2.VideoCapture(str(tmp_path / "overlay.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 4
    assert (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))) == (
        64,
        48,
    )
