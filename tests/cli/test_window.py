"""``vinenav window``: JSON lines, human lines, overlays and one-line errors."""

from __future__ import annotations

import json
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from vinenav.cli import main as cli
from vinenav.core.camera import Intrinsics
from vinenav.synthetic.scenes import RowScene, corridor_frame, render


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
    records = [json.loads(line) for line in lines]
    # Nobody said which camera: the depth stream's (Table 4), and the record says so.
    assert [r.pop("camera") for r in records] == [DEPTH_ASSUMED, DEPTH_ASSUMED]
    # The corridor's near field is a wall 1.5 m ahead: no ground, the configured mount.
    mounts = [r.pop("mount") for r in records]
    assert mounts[0] == {
        "height_m": 0.45,
        "pitch_deg": 0.0,
        "roll_deg": 0.0,
        "estimated": False,
        "fits": 0,
        "rejected": 1,
        "seen": None,
    }
    assert records == [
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
            # The wall 1.5 m ahead of the camera (1.7 m of the base) stands in the lane,
            # within row_end.occluder_range_m (2 m): it hides what lies beyond, so the frame
            # is no row-end evidence (no distance).
            "row_end": {"distance_m": None, "ending": False, "event": False, "rows": 0},
            "lateral_m": None,  # the paper's law: no lane estimate
            "heading_rad": -0.3004,  # -atan(120 / 387.3425): the row end lies right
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
            "row_end": {"distance_m": None, "ending": False, "event": False, "rows": 0},
            "lateral_m": None,
            "heading_rad": None,
        },
    ]


DEPTH = {
    "source": "depth",
    "fx": 387.342498779297,
    "fy": 387.342498779297,
    "cx": 321.910675048828,
    "cy": 236.759078979492,
    "width": 640,
    "height": 480,
}
DEPTH_ASSUMED = {**DEPTH, "assumed": True}


def lane_png(path: Path, fx: float, size: tuple[int, int] = (640, 480)) -> Path:
    """A lane from 0.45 m seen with focal length ``fx`` (Table 4's principal point, scaled)."""
    w, h = size
    intr = Intrinsics(width=w, height=h, fx=fx, fy=fx, cx=321.91 * w / 640, cy=236.76 * h / 480)
    return png(path, render(RowScene(camera_height_m=0.45, noise_k=0.01), intr, 1)[0])


def records(capsys: pytest.CaptureFixture[str]) -> list[dict[str, object]]:
    return [json.loads(line) for line in capsys.readouterr().out.splitlines()]


def test_camera_depth_is_the_configured_depth_stream(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = lane_png(tmp_path / "lane.png", 387.342498779297)
    assert cli.main(["window", "--camera", "depth", str(path), "--json"]) == 0
    captured = capsys.readouterr()
    (record,) = [json.loads(line) for line in captured.out.splitlines()]
    assert record["camera"] == DEPTH and captured.err == ""
    assert record["command"]["source"] == "depth"  # not an obstacle stop: the ground is ground
    assert {"window", "d_px"} <= set(record) and "reason" in record["command"]
    # The ground confirms the configured mount (0.45 m, level): it is kept as configured.
    assert record["mount"]["fits"] == 1 and record["mount"]["estimated"] is False


def test_another_png_size_scales_the_intrinsics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = lane_png(tmp_path / "small.png", 387.342498779297 / 2, (320, 240))
    assert cli.main(["window", "--camera", "depth", str(path), "--json"]) == 0
    (record,) = records(capsys)
    assert record["camera"] == {
        "source": "depth",
        "fx": 387.342498779297 / 2,
        "fy": 387.342498779297 / 2,
        "cx": 321.910675048828 / 2,
        "cy": 236.759078979492 / 2,
        "width": 320,
        "height": 240,
    }


def test_camera_color_and_a_config_that_says_aligned(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = lane_png(tmp_path / "lane.png", 617.4224243164)
    colour = {"fx": 617.4224243164, "fy": 617.789978027344, "cx": 316.722351074219}
    assert cli.main(["window", "--camera", "color", str(path), "--json"]) == 0
    (record,) = records(capsys)
    assert record["camera"]["source"] == "color"
    assert {k: record["camera"][k] for k in colour} == colour
    # camera.aligned set in the configuration decides when no flag is given, without a warning.
    assert cli.main(["window", str(path), "--json", "--set", "camera.aligned=true"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["camera"]["source"] == "color" and captured.err == ""
    assert cli.main(["window", str(path), "--json", "--set", "camera.aligned=false"]) == 0
    assert json.loads(capsys.readouterr().out)["camera"] == DEPTH


def test_the_default_warns_which_camera_it_assumed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = lane_png(tmp_path / "lane.png", 387.342498779297)
    assert cli.main(["window", str(path)]) == 0
    captured = capsys.readouterr()
    assert captured.out.splitlines()[0] == (
        "camera: depth (assumed): fx 387.34 fy 387.34 cx 321.91 cy 236.76 at 640x480 "
        "(scaled to each PNG's size)"
    )
    assert "no --camera or --camera-info: the PNGs are read with the DEPTH stream's" in captured.err


@pytest.mark.parametrize(
    ("name", "text"),
    [
        (
            "ost.yaml",
            "image_width: 640\nimage_height: 480\ncamera_name: depth\ncamera_matrix:\n"
            "  rows: 3\n  cols: 3\n  data: [400.0, 0.0, 320.5, 0.0, 401.0, 240.5, 0.0, 0.0, 1.0]\n"
            "distortion_model: plumb_bob\n",
        ),
        (
            "info.json",
            '{"header": {"frame_id": "d"}, "height": 480, "width": 640, "distortion_model": '
            '"plumb_bob", "d": [0, 0, 0, 0, 0], '
            '"k": [400.0, 0.0, 320.5, 0.0, 401.0, 240.5, 0.0, 0.0, 1.0]}',
        ),
        (
            "rs.json",
            '{"width": 640, "height": 480, "fx": 400.0, "fy": 401.0, "ppx": 320.5, '
            '"ppy": 240.5, "model": "Brown Conrady", "coeffs": [0, 0, 0, 0, 0]}',
        ),
    ],
)
def test_camera_info_files(
    tmp_path: Path, name: str, text: str, capsys: pytest.CaptureFixture[str]
) -> None:
    info = tmp_path / name
    info.write_text(text)
    path = lane_png(tmp_path / "lane.png", 400.0)
    assert cli.main(["window", "--camera-info", str(info), str(path), "--json"]) == 0
    (record,) = records(capsys)
    assert record["camera"] == {
        "source": str(info),
        "fx": 400.0,
        "fy": 401.0,
        "cx": 320.5,
        "cy": 240.5,
        "width": 640,
        "height": 480,
    }


def test_bad_camera_info_is_one_error_line(
    tmp_path: Path, frames: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    info = tmp_path / "bad.yaml"
    info.write_text("image_width: 640\nimage_height: 480\ncamera_matrix: {data: [1, 2]}\n")
    assert cli.main(["window", "--camera-info", str(info), str(frames[0])]) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {info}: camera_matrix must hold 9 numbers (row-major 3x3), got [1, 2]\n"
    )
    with pytest.raises(SystemExit) as exc:
        cli.main(["window", "--camera", "depth", "--camera-info", str(info), str(frames[0])])
    assert exc.value.code == 2
    assert "argument --camera-info: not allowed with argument --camera" in capsys.readouterr().err


def test_human_output(
    frames: tuple[Path, Path], capsys: pytest.CaptureFixture[str], paper_law: Path
) -> None:
    right, blank = frames
    assert cli.main(["window", str(right), str(blank), "--config", str(paper_law)]) == 0
    out = capsys.readouterr().out.splitlines()[1:]  # after the camera line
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
    # --camera said, so stderr holds only the bad files' lines (no camera-model warning).
    assert cli.main(["window", *argv, "--json", "--camera", "depth"]) == 1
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
    assert cli.main(["window", *argv, "--camera", "depth"]) == 1
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert lines[0].startswith("camera: depth: fx 387.34")  # the camera model, said first
    assert [line.split(":")[0] for line in lines[1:]] == [str(right), str(blank)]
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
