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
        ("dir", "is a directory, not a depth PNG"),
        (
            np.zeros((48, 64), np.uint8),
            r"not a 16-bit single-channel depth PNG \(got uint8, 1 channel\)",
        ),
        (
            np.zeros((48, 64, 3), np.uint16),
            r"not a 16-bit single-channel depth PNG \(got uint16, 3 channels\)",
        ),
        (b"not a png", "not an image OpenCV can read"),
        ("cut", r"a PNG cut short \(it ends before its last chunk\)"),
    ],
)
def test_bad_files_are_one_error_line(
    tmp_path: Path, make: object, message: str, capfd: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.png"
    if isinstance(make, np.ndarray):
        png(path, make)
    elif isinstance(make, bytes):
        path.write_bytes(make)
    elif make == "dir":
        path.mkdir()
    elif make == "cut":
        whole = png(tmp_path / "whole.png", corridor_frame((48, 64), [(20, 10, 8, 8)])).read_bytes()
        path.write_bytes(whole[: len(whole) // 2])
    assert cli.main(["window", str(path), "--json"]) == 1
    captured = capfd.readouterr()  # the file descriptors: libpng's own lines would show here
    assert captured.err.count("\n") == 1
    assert captured.err.startswith(f"ERROR: {path}: ")
    assert re.search(message, captured.err)
    error = json.loads(captured.out)  # one JSON object for the bad file
    assert error["file"] == str(path) and re.fullmatch(message, error["error"])


def test_the_batch_goes_on_past_bad_files(
    frames: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Review finding 7: the first undecodable file ended the batch; later files got nothing.
    right, blank = frames
    cut = tmp_path / "cut.png"
    cut.write_bytes(right.read_bytes()[:200])
    gone = tmp_path / "gone.png"
    argv = [str(right), str(cut), str(gone), str(blank)]
    assert cli.main(["window", *argv, "--json"]) == 1
    captured = capsys.readouterr()
    records = [json.loads(line) for line in captured.out.splitlines()]
    assert [r["file"] for r in records] == argv
    assert records[0]["command"]["source"] == "depth"
    assert records[1] == {
        "file": str(cut),
        "error": "a PNG cut short (it ends before its last chunk)",
    }
    assert records[2] == {"file": str(gone), "error": "no such file"}
    assert records[3]["command"]["reason"] == "no valid depth"
    assert captured.err.splitlines() == [
        f"ERROR: {cut}: a PNG cut short (it ends before its last chunk)",
        f"ERROR: {gone}: no such file",
    ]
    # Without --json: the good files' lines on stdout, the bad ones on stderr; exit 1.
    assert cli.main(["window", *argv]) == 1
    captured = capsys.readouterr()
    assert [line.split(":")[0] for line in captured.out.splitlines()] == [str(right), str(blank)]
    assert len(captured.err.splitlines()) == 2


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


def test_overlays_of_inputs_with_the_same_stem_do_not_replace_each_other(
    frames: tuple[Path, Path], tmp_path: Path
) -> None:
    right, blank = frames
    other = tmp_path / "sub"
    other.mkdir()
    twin = png(other / "right.png", np.zeros((480, 640), np.uint16))
    out_dir = tmp_path / "overlays"
    assert cli.main(["window", str(right), str(twin), "--overlay", str(out_dir)]) == 0
    assert sorted(p.name for p in out_dir.iterdir()) == ["right.png", "right_2.png"]
    # The first is the lane (an arrow), the second the blank frame (a stop): they differ.
    first = cv2.imread(str(out_dir / "right.png"))
    second = cv2.imread(str(out_dir / "right_2.png"))
    assert not np.array_equal(first, second)


def test_existing_overlays_and_montage_need_overwrite(
    frames: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    right, _ = frames
    out_dir = tmp_path / "overlays"
    out_dir.mkdir()
    (out_dir / "right.png").write_bytes(b"mine")
    assert cli.main(["window", str(right), "--overlay", str(out_dir), "--json"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""  # refused before any work
    assert captured.err == (
        f"ERROR: {out_dir / 'right.png'} exists; pass --overwrite to replace it\n"
    )
    assert (out_dir / "right.png").read_bytes() == b"mine"
    montage_png = tmp_path / "m.png"
    args = ["window", str(right), "--overlay", str(out_dir), "--montage", str(montage_png)]
    assert cli.main([*args, "--overwrite"]) == 0
    assert cv2.imread(str(out_dir / "right.png")).shape == (480, 640, 3)
    assert sorted(p.name for p in out_dir.iterdir()) == ["right.png"]  # no temporaries left
    assert montage_png.is_file()


def test_an_input_is_never_an_output(
    frames: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    right, _ = frames
    before = right.read_bytes()
    # The overlay of tmp_path/right.png in tmp_path is tmp_path/right.png itself.
    assert cli.main(["window", str(right), "--overlay", str(tmp_path), "--overwrite"]) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {right} is the input of this command; write the output elsewhere\n"
    )
    assert cli.main(["window", str(right), "--montage", str(right), "--overwrite"]) == 1
    assert "is the input of this command" in capsys.readouterr().err
    assert right.read_bytes() == before


@pytest.mark.parametrize("name", ["m.xyz", "m"])
def test_a_montage_opencv_cannot_write_is_refused_first(
    frames: tuple[Path, Path], tmp_path: Path, name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    montage_path = tmp_path / name
    assert cli.main(["window", str(frames[0]), "--json", "--montage", str(montage_path)]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""  # before any work (it used to fail after the JSON)
    assert captured.err == (
        f"ERROR: --montage {montage_path}: OpenCV cannot write this kind of picture "
        "(use .png or .jpg)\n"
    )
