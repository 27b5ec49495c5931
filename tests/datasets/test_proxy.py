"""The held-out proxy family: an independent renderer, its truth and mirrored pairs."""

from __future__ import annotations

import csv
from pathlib import Path

import cv2
import numpy as np
import pytest

from vinenav.cli.main import main
from vinenav.datasets.layout import read_manifest
from vinenav.datasets.proxy import ProxyConfig, ProxyScene, mirrored, render, truth_label


def test_truth_label_follows_rep_103() -> None:
    assert truth_label(12.0, 10.0) == "left"  # turned left: points at the row's left side
    assert truth_label(-12.0, 10.0) == "right"
    assert truth_label(9.99, 10.0) == "center"
    assert truth_label(-10.0, 10.0) == "right"


def test_render_is_seeded_and_sized() -> None:
    a = render(ProxyScene(yaw_deg=5.0, seed=3), (60, 80))
    assert a.shape == (60, 80, 3) and a.dtype == np.uint8
    assert np.array_equal(a, render(ProxyScene(yaw_deg=5.0, seed=3), (60, 80)))
    assert not np.array_equal(a, render(ProxyScene(yaw_deg=5.0, seed=4), (60, 80)))


def test_the_sky_is_above_and_the_ground_below_a_level_camera() -> None:
    img = render(ProxyScene(style="dusty", seed=1), (120, 160)).astype(float)
    sky, ground = img[2, 80], img[117, 80]
    # dusty: sky near (240, 238, 230) at the horizon, soil near (200, 185, 160)
    assert sky.mean() > ground.mean()


def test_mirrored_scene_negates_the_pose() -> None:
    s = ProxyScene(yaw_deg=20.0, offset_m=0.3, roll_deg=2.0, sun_azimuth_deg=40.0)
    m = mirrored(s)
    assert (m.yaw_deg, m.offset_m, m.roll_deg, m.sun_azimuth_deg) == (-20.0, -0.3, -2.0, -40.0)
    assert m.height_m == s.height_m and m.hfov_deg == s.hfov_deg


def test_config_bounds() -> None:
    with pytest.raises(ValueError, match="boundary_deg 70.0 must lie in"):
        ProxyConfig(boundary_deg=70.0)
    with pytest.raises(ValueError, match=r"margin_deg 10.0 must lie in \[0, boundary_deg\)"):
        ProxyConfig(margin_deg=10.0)
    with pytest.raises(ValueError, match="unknown proxy style 'summer'"):
        ProxyConfig(styles=("summer",))


def test_cli_writes_mirrored_pairs_in_the_data_set_format(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "proxy"
    argv = ["dataset", "proxy", "--out", str(out), "--n", "3", "--seed", "2", "--size", "48", "64"]
    assert main(argv) == 0
    assert "wrote 6 proxy frames (3 mirrored pairs)" in capsys.readouterr().out
    samples = read_manifest(out)
    # Scenes take the classes in turn; each mirror swaps left and right.
    assert [s.label for s in samples] == ["left", "right", "center", "center", "right", "left"]
    assert all(s.split == "test" and s.source == "proxy" for s in samples)
    for a, b in zip(samples[::2], samples[1::2], strict=True):
        assert b.yaw_deg == pytest.approx(-a.yaw_deg)
        img_a, img_b = cv2.imread(str(out / a.path)), cv2.imread(str(out / b.path))
        assert np.array_equal(img_a[:, ::-1], img_b)
    with (out / "truth.csv").open() as fh:
        truth = list(csv.DictReader(fh))
    assert [t["path"] for t in truth] == [s.path for s in samples]
    assert all(45.0 <= float(t["hfov_deg"]) <= 95.0 for t in truth)
    # The output rule: a second run keeps the first unless --overwrite.
    assert main(argv) == 1
    assert "pass --overwrite to replace it" in capsys.readouterr().err
    assert main([*argv, "--overwrite"]) == 0


def test_cli_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = str(tmp_path / "p")
    assert main(["dataset", "proxy", "--out", out, "--n", "0"]) == 1
    assert capsys.readouterr().err == "ERROR: --n must be at least 1, got 0\n"
    assert main(["dataset", "proxy", "--out", out, "--n", "1", "--margin-deg", "12"]) == 1
    assert "margin_deg 12.0 must lie in [0, boundary_deg)" in capsys.readouterr().err
