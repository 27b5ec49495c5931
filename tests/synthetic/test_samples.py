"""The sample frames on disk, and what the depth layer says about each."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from vinenav.cli import main as cli
from vinenav.synthetic.samples import SAMPLES


def test_samples_through_vinenav_window(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["samples", str(tmp_path / "s")]) == 0
    paths = capsys.readouterr().out.split()
    assert [Path(p).name for p in paths] == [f"{name}_depth.png" for name in SAMPLES]
    depth = cv2.imread(paths[0], cv2.IMREAD_UNCHANGED)
    assert depth.dtype == np.uint16 and depth.shape == (480, 640)
    assert cv2.imread(str(tmp_path / "s" / "a_centred_rgb.png")).shape == (480, 640, 3)

    montage = tmp_path / "m.png"
    assert cli.main(["window", *paths, "--json", "--montage", str(montage)]) == 0
    out = {
        Path(r["file"]).name[:-10]: r
        for r in map(json.loads, capsys.readouterr().out.split("\n")[:-1])
    }
    assert out["g_washout"]["command"]["reason"] == "too little valid depth"
    assert out["h_obstacle"]["command"]["source"] == "obstacle"
    assert out["b_offset_yawed"]["d_px"] < 0  # camera turned right: the row end is to the left
    assert out["b_offset_yawed"]["command"]["angular"] > 0  # so the robot turns left
    for name in ("a_centred", "d_canopy_gap", "f_holes_noise"):
        assert abs(out[name]["d_px"]) <= 8  # straight down the lane (colour cx = 316.7)
    # 8 tiles of 320 x 240, 4 per row
    assert cv2.imread(str(montage)).shape == (480, 1280, 3)


def test_control_law_plot(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from vinenav.synthetic.samples import plot_control_law

    path = plot_control_law(tmp_path / "plots" / "control.png")
    image = cv2.imread(str(path))
    assert image is not None and image.shape == (320, 900, 3)  # 9 x 3.2 in at 100 dpi
