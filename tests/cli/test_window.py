"""``vinenav window``: JSON lines, human lines, overlays and one-line errors."""

from __future__ import annotations

import json
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from vinenav.cli import main as cli
from vinenav.synthetic.scenes import corridor_frame


def png(path: Path, image: np.ndarray) -> Path:
    assert cv2.imwrite(str(path), image)
    return path


@pytest.fixture
def frames(tmp_path: Path) -> tuple[Path, Path]:
    right = png(tmp_path / "right.png", corridor_frame((480, 640), [(400, 200, 80, 80)]))
    blank = png(tmp_path / "blank.png", np.zeros((480, 640), np.uint16))
    return right, blank


def test_json_lines(
    frames: tuple[Path, Path], capsys: pytest.CaptureFixture[str], paper_law: Path
) -> None:
    right, blank = frames
    assert cli.main(["window", str(right), str(blank), "--json", "--config", str(paper_law)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [json.loads(line) for line in lines] == [
        {
            "file": str(right),
            "window": {"x": 400, "y": 200, "w": 80, "h": 80, "area": 6400},
            "d_px": 120.0,
            # (120 / 320)^2 = 0.140625
            "command": {
                "linear": 0.859375,
                "angular": -0.140625,
                "source": "depth",
                "reason": "window found",
            },
        },
        {
            "file": str(blank),
            "window": None,
            "d_px": None,
            "command": {
                "linear": 0.0,
                "angular": 0.0,
                "source": "stop",
                "reason": "no valid depth",
            },
        },
    ]


def test_human_output(
    frames: tuple[Path, Path], capsys: pytest.CaptureFixture[str], paper_law: Path
) -> None:
    right, blank = frames
    assert cli.main(["window", str(right), str(blank), "--config", str(paper_law)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert (
        out[0]
        == f"{right}: d  +120 px  linear 0.859 m/s  angular -0.141 rad/s  [depth: window found]"
    )
    assert (
        out[1]
        == f"{blank}: d      -    linear 0.000 m/s  angular +0.000 rad/s  [stop: no valid depth]"
    )


def test_overlay_pictures(frames: tuple[Path, Path], tmp_path: Path) -> None:
    out_dir = tmp_path / "overlays"
    assert cli.main(["window", *map(str, frames), "--overlay", str(out_dir)]) == 0
    image = cv2.imread(str(out_dir / "right.png"))
    assert image is not None and image.shape == (480, 640, 3)
    assert (out_dir / "blank.png").is_file()


def test_config_is_applied(
    frames: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "c.yaml"
    config.write_text(
        "control:\n  max_linear_m_s: 0.5\n  max_angular_rad_s: 2.0\n"
        "lane:\n  gain_rad_s_per_m: 0.0\n"
    )
    assert cli.main(["window", str(frames[0]), "--json", "--config", str(config)]) == 0
    command = json.loads(capsys.readouterr().out)["command"]
    assert (command["linear"], command["angular"]) == (0.4296875, -0.28125)


def test_obstacle_in_a_frame(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    depth = corridor_frame((480, 640), [(400, 200, 80, 80)])
    depth[150:250, 250:350] = 500
    path = png(tmp_path / "box.png", depth)
    assert cli.main(["window", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["command"]["source"] == "obstacle"


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (None, "no such file"),
        (
            np.zeros((48, 64), np.uint8),
            r"not a 16-bit single-channel depth PNG \(got uint8, 1 channel\)",
        ),
        (
            np.zeros((48, 64, 3), np.uint16),
            r"not a 16-bit single-channel depth PNG \(got uint16, 3 channels\)",
        ),
        (b"not a png", "not an image OpenCV can read"),
    ],
)
def test_bad_files_are_one_error_line(
    tmp_path: Path, make: object, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.png"
    if isinstance(make, np.ndarray):
        png(path, make)
    elif isinstance(make, bytes):
        path.write_bytes(make)
    assert cli.main(["window", str(path), "--json"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1
    assert captured.err.startswith(f"ERROR: {path}: ")
    assert re.search(message, captured.err)


def test_missing_file_stops_before_any_output(
    frames: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["window", str(frames[0]), str(tmp_path / "gone.png"), "--json"]) == 1
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == f"ERROR: {tmp_path / 'gone.png'}: no such file\n"


def test_bad_config_names_the_key(
    frames: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "c.yaml"
    config.write_text("detector:\n  far_ratio: 2\n")
    assert cli.main(["window", str(frames[0]), "--config", str(config)]) == 1
    assert (
        capsys.readouterr().err
        == f"ERROR: {config}: detector.far_ratio: 2.0 must be less than 1.0\n"
    )
