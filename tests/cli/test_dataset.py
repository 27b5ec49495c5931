"""``vinenav dataset``: from-video, synth and split through the CLI."""

from __future__ import annotations

import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
import pytest

from vinenav.cli.main import main
from vinenav.datasets.layout import Sample, read_manifest, write_manifest


def write_video(path: Path, sharp: set[int], n: int = 12) -> None:
    rng = np.random.default_rng(1)
    base = np.kron(rng.integers(0, 2, (12, 16)) * 255, np.ones((8, 8))).astype(np.uint8)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (128, 96))
    for i in range(n):
        img = base if i in sharp else cv2.GaussianBlur(base, (0, 0), 4)
        writer.write(cv2.cvtColor(img, cv2.COLOR_GRAY2BGR))
    writer.release()


def test_from_video(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_video(tmp_path / "v.avi", sharp={4, 7})
    out = tmp_path / "ds"
    rc = main(
        [
            "dataset",
            "from-video",
            str(tmp_path / "v.avi"),
            "--label",
            "center",
            "--out",
            str(out),
            "--domain",
            "field",
        ]
    )
    assert rc == 0
    assert "kept 2 frames as 'center'" in capsys.readouterr().out
    assert [s.path for s in read_manifest(out)] == ["center/v_000004.png", "center/v_000007.png"]


def test_from_video_error_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(
        [
            "dataset",
            "from-video",
            str(tmp_path / "none.avi"),
            "--label",
            "left",
            "--out",
            str(tmp_path / "ds"),
        ]
    )
    assert rc == 1
    assert capsys.readouterr().err.strip().endswith("none.avi: cannot open video")


def write_samples(root: Path) -> None:
    labels = ("left", "center", "right")
    write_manifest(
        root,
        [
            Sample(f"{labels[i % 3]}/{d}{i}.png", labels[i % 3], "sim", d)
            for d in ("a", "b", "c", "d", "e")
            for i in range(60)
        ],
    )


def test_split_random_and_by_domain(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_samples(tmp_path)
    assert main(["dataset", "split", str(tmp_path), "--seed", "1"]) == 0
    # 100 per class: 70 / 15 / 15
    assert Counter(s.split for s in read_manifest(tmp_path)) == {
        "train": 210,
        "val": 45,
        "test": 45,
    }
    # the split is this command's output: a second one replaces it only with --overwrite
    by_domain = ["dataset", "split", str(tmp_path), "--by-domain", "c", "--share", "0.18"]
    assert main(by_domain) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {tmp_path}/manifest.csv already has a split (300 of 300 samples); "
        "pass --overwrite to replace it\n"
    )
    assert main([*by_domain, "--overwrite"]) == 0
    rows = read_manifest(tmp_path)
    assert sum(1 for s in rows if s.split in ("train", "val")) == 54  # 0.18 * 300
    assert {s.domain for s in rows if s.split == "test"} == {"a", "b", "d", "e"}
    assert "unused 6" in capsys.readouterr().out


def test_split_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_samples(tmp_path)
    assert main(["dataset", "split", str(tmp_path), "--share", "0.2"]) == 1
    assert "--share needs --by-domain" in capsys.readouterr().err
    assert main(["dataset", "split", str(tmp_path), "--by-domain", "x"]) == 1
    assert "domain 'x' not in the data set" in capsys.readouterr().err
    assert main(["dataset", "split", str(tmp_path / "nothing")]) == 1
    assert "no manifest" in capsys.readouterr().err


def vinenav(*args: str) -> subprocess.CompletedProcess[str]:
    """The CLI in its own process: MuJoCo's EGL context and torch do not share a process
    safely (importing torch after an EGL context segfaults), and the suite imports torch."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    cmd = [sys.executable, "-m", "vinenav", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)


@pytest.mark.sim
def test_synth_small(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    proc = vinenav(
        "dataset",
        "synth",
        "--out",
        str(tmp_path / "s"),
        "--n",
        "6",
        "--size",
        "48",
        "64",
        "--vineyard",
        "dormant",
        "--seed",
        "2",
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "wrote 6 frames" in proc.stdout
    rows = read_manifest(tmp_path / "s")
    assert Counter(s.label for s in rows) == {"left": 2, "center": 2, "right": 2}
    assert {s.domain for s in rows} == {"dormant"}
    assert cv2.imread(str(tmp_path / "s" / rows[0].path)).shape == (48, 64, 3)


@pytest.mark.sim
def test_synth_randomized_with_out_of_distribution_frames(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    out = tmp_path / "r"
    args = ["dataset", "synth", "--out", str(out), "--n", "6", "--size", "30", "40"]
    proc = vinenav(*args, "--style", "randomized", "--ood-share", "0.5", "--vineyard", "dormant")
    assert proc.returncode == 0, proc.stderr[-2000:]
    # 6 row frames and round(0.5 x 6) = 3 with no row.
    assert "wrote 9 frames" in proc.stdout and "'ood': 3" in proc.stdout
    rows = read_manifest(out)
    assert Counter(s.source for s in rows) == {"sim": 6, "ood": 3}
    proc = vinenav(
        *[a if a != str(out) else str(tmp_path / "c") for a in args], "--ood-share", "0.2"
    )
    assert proc.returncode == 1
    assert "out-of-distribution frames need --style randomized" in proc.stderr


def test_synth_errors(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    proc = vinenav("dataset", "synth", "--out", str(tmp_path), "--n", "3", "--vineyard", "moon")
    assert proc.returncode == 1
    assert "unknown vineyard preset 'moon'" in proc.stderr
    proc = vinenav("dataset", "synth", "--out", str(tmp_path), "--n", "0")
    assert proc.returncode == 1
    assert "--n must be at least 1, got 0" in proc.stderr


def test_split_refuses_a_row_outside_the_data_set(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write_samples(tmp_path / "set")
    manifest = tmp_path / "set" / "manifest.csv"
    text = manifest.read_text().splitlines()
    first = text[1].split(",")
    text[1] = ",".join(["../outside_secret.png", *first[1:]])
    manifest.write_text("\n".join(text) + "\n")
    assert main(["dataset", "split", str(tmp_path / "set")]) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {manifest}:2: path '../outside_secret.png' leaves the data set "
        "(a '..' component); rows must be relative paths inside its folder\n"
    )
