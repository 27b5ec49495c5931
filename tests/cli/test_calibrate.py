"""``vinenav calibrate``: the mount a recording or PNGs show, thresholds, a YAML others take."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from vinenav.cli.main import main
from vinenav.core.camera import CameraConfig
from vinenav.core.settings import load_config
from vinenav.io.bags import BagFamily, write_frames_bag
from vinenav.synthetic.scenes import RowScene, render

DEPTH = CameraConfig().depth


def lanes(n: int) -> list[np.ndarray]:
    """Lanes seen from 0.38 m, tilted 4 deg down (vinenav pitch -4), offsets and yaws varying."""
    rng = np.random.default_rng(1)
    out = []
    for i in range(n):
        scene = RowScene(
            camera_height_m=0.38,
            pitch_deg=4.0,
            noise_k=0.01,
            lateral_offset_m=float(rng.uniform(-0.3, 0.3)),
            yaw_deg=float(rng.uniform(-10, 10)),
            row_end_m=float(rng.uniform(10, 40)),
        )
        out.append(render(scene, DEPTH, i)[0])
    return out


def test_pngs_report_the_mount_and_write_a_yaml_the_others_take(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pngs = []
    for i, depth in enumerate(lanes(6)):
        pngs.append(tmp_path / f"f{i}.png")
        assert cv2.imwrite(str(pngs[-1]), depth)
    out = tmp_path / "calibrated.yaml"
    args = ["calibrate", "--camera", "depth", *map(str, pngs), "--out", str(out), "--json"]
    assert main(args) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["frames"] == 6 and report["ground_fits"] == 6 and report["windows"] == 6
    mount = report["mount"]
    assert abs(mount["height_m"]["median"] - 0.38) < 0.01
    assert abs(mount["pitch_deg"]["median"] - -4.0) < 0.3
    assert abs(mount["roll_deg"]["median"]) < 0.3
    assert mount["height_m"]["iqr"] < 0.01
    t = report["thresholds"]
    # The windows' near edge lies above the canopy around them, the candidate between the two.
    assert t["row_end_ratio_median"] > t["far_ratio"] > t["canopy_ratio_median"]
    assert 0.0 <= t["min_border_ratio"] <= 1.0
    # The YAML: camera.mount and detector keys, read by the one loader and by other commands.
    cfg = load_config(out)
    assert cfg.camera.mount.height_m == report["yaml"]["camera"]["mount"]["height_m"]
    assert cfg.camera.mount.pitch_deg == report["yaml"]["camera"]["mount"]["pitch_deg"]
    assert cfg.detector.far_ratio == t["far_ratio"]
    assert cfg.detector.min_border_ratio == t["min_border_ratio"]
    assert cfg.camera.mount.forward_m == CameraConfig().mount.forward_m  # untouched: default
    assert main(["window", "--camera", "depth", str(pngs[0]), "--config", str(out)]) == 0
    assert "[depth: window found" in capsys.readouterr().out


def test_a_recording_uses_its_camera_info(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rgb = np.zeros((480, 640, 3), np.uint8)
    bag = tmp_path / "rec.mcap"
    frames = [(1.0 + i, d, rgb) for i, d in enumerate(lanes(3))]
    write_frames_bag(bag, BagFamily.MCAP, frames, depth_info=DEPTH)
    assert main(["calibrate", str(bag), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["frames"] == 3 and abs(report["mount"]["height_m"]["median"] - 0.38) < 0.01
    # The same frames read with the configured colour intrinsics would not show 0.38 m.
    bare = tmp_path / "bare.mcap"
    write_frames_bag(bare, BagFamily.MCAP, frames)
    assert main(["calibrate", str(bare), "--json"]) == 0
    wrong = json.loads(capsys.readouterr().out)["mount"]
    assert wrong is None or abs(wrong["height_m"]["median"] - 0.38) > 0.05


def test_no_ground_no_window_the_yaml_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    png = tmp_path / "wall.png"
    assert cv2.imwrite(str(png), np.full((480, 640), 1500, np.uint16))
    out = tmp_path / "c.yaml"
    assert main(["calibrate", "--camera", "depth", str(png), "--out", str(out)]) == 0
    text = out.read_text()
    assert "# no ground-plane fit was accepted: camera.mount not set\n" in text
    assert "# the detector found no window: detector thresholds not set\n" in text
    assert load_config(out) == load_config(None)
    assert "mount: no ground-plane fit accepted" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["gone.png"], "gone.png: no such file"),
        (["a.png", "b.bag"], "give one recording, or any number of 16-bit depth PNGs"),
        (["b.bag", "--camera", "depth"], "--camera / --camera-info are for PNGs"),
        (["a.png", "--frames", "0"], "--frames 0 must be positive"),
    ],
)
def test_refusals(
    tmp_path: Path, argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    for name in ("a.png", "b.bag"):
        (tmp_path / name).write_bytes(b"x")
    argv = [str(tmp_path / a) if a.endswith((".png", ".bag")) else a for a in argv]
    assert main(["calibrate", *argv]) == 1
    assert message in capsys.readouterr().err


def test_the_yaml_never_replaces_an_existing_file_unasked_nor_its_own_config(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    png = tmp_path / "f0.png"
    assert cv2.imwrite(str(png), lanes(1)[0])
    mine = tmp_path / "mine.yaml"
    mine.write_text("control:\n  max_linear_m_s: 0.9\n")
    base = ["calibrate", "--camera", "depth", str(png)]
    # An existing file is kept (and refused before any work) unless --overwrite is given.
    assert main([*base, "--out", str(mine)]) == 1
    assert f"{mine} exists; pass --overwrite to replace it" in capsys.readouterr().err
    assert mine.read_text() == "control:\n  max_linear_m_s: 0.9\n"
    # The configuration this run reads is an input: never written, even with --overwrite.
    assert main([*base, "--config", str(mine), "--out", str(mine), "--overwrite"]) == 1
    assert "is the input of this command" in capsys.readouterr().err
    assert mine.read_text() == "control:\n  max_linear_m_s: 0.9\n"
    assert main([*base, "--out", str(mine), "--overwrite"]) == 0
    assert mine.read_text().startswith("# vinenav calibrate: 1 frames of ")
    assert load_config(mine).control == load_config().control  # the old keys are gone
