"""Learning from the field: a recording -> auto-labels from depth -> fine-tune -> export."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from vinenav.cli.main import main
from vinenav.core.camera import frame_intrinsics, scaled
from vinenav.core.settings import VinenavConfig
from vinenav.datasets.from_recording import yaw_from_d
from vinenav.datasets.layout import read_manifest
from vinenav.io.bags import BagFamily
from vinenav.io.bags.writer import write_frames_bag
from vinenav.synthetic.scenes import RowScene, render

#: Blocks of the recording: yaw of the camera, frames; each starts with a washed-out frame.
BLOCKS = ((0.0, 12), (25.0, 12), (-25.0, 12), (8.0, 6))
STEP_S = 0.2


def record(path: Path, camera_info: bool = True) -> Path:
    """The blocks at 320 x 240; ``camera_info`` False: no CameraInfo, rendered with the lens
    the planner then takes (the configured frame intrinsics, scaled to the frames)."""
    camera = VinenavConfig().camera
    intr = scaled(camera.depth if camera_info else frame_intrinsics(camera), 320, 240)
    frames = []
    t = 100.0
    for yaw, n in BLOCKS:
        depth, rgb = render(RowScene(yaw_deg=yaw, washout=1.0), intr, seed=3)
        frames.append((t, depth, rgb))  # the depth layer is unsure: skipped
        t += STEP_S
        for i in range(n):
            depth, rgb = render(RowScene(yaw_deg=yaw), intr, seed=10 + i)
            frames.append((t, depth, rgb))
            t += STEP_S
    info = intr if camera_info else None
    write_frames_bag(path, BagFamily.ROS1, frames, depth_info=info, color_info=info)
    return path


def test_yaw_from_d() -> None:
    # The row end 100 px right of the principal point with fx 100: turned 45 deg left.
    assert yaw_from_d(100.0, 100.0) == pytest.approx(45.0)
    assert yaw_from_d(-50.0, 200.0) == pytest.approx(-math.degrees(math.atan(0.25)))


@pytest.mark.train
def test_recording_to_finetuned_export(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import torch

    from vinenav.cnn.runtime import OnnxClassifier
    from vinenav.training.models import build_model, save_checkpoint

    torch.set_num_threads(1)
    bag = record(tmp_path / "field.bag")
    data = tmp_path / "field_set"
    assert main(["autolabel", "--recording", str(bag), "--out", str(data), "--no-progress"]) == 0
    assert "12 of 46 frames labelled" in capsys.readouterr().out
    samples = read_manifest(data)
    # Per 12-frame block: two frames to become stable, then one label every 0.6 s (the
    # 0.5 s per-class interval at 0.2 s a frame): at 0.4, 1.0, 1.6 and 2.2 s = 4 labels.
    # The 8 deg block lies in the dead band between centre and side: none.
    assert [s.label for s in samples] == ["center"] * 4 + ["left"] * 4 + ["right"] * 4
    assert {s.split for s in samples} <= {"train", "val"}
    assert all(s.source == "auto" and s.domain == "field" for s in samples)
    for s in samples:
        truth = {"center": 0.0, "left": 25.0, "right": -25.0}[s.label]
        assert s.yaw_deg is not None and abs(s.yaw_deg - truth) < 2.0  # heading from d
    summary = json.loads((data / "autolabel.json").read_text())
    assert summary["frames"] == 46
    assert summary["labels"] == {"center": 4, "left": 4, "right": 4}
    assert summary["reasons"]["depth layer not in control"] == 4
    assert summary["reasons"]["d between classes"] == 4
    # The output rule: the summary is kept unless --overwrite.
    assert main(["autolabel", "--recording", str(bag), "--out", str(data)]) == 1
    assert "pass --overwrite to replace it" in capsys.readouterr().err

    base = tmp_path / "base"
    torch.manual_seed(0)
    save_checkpoint(base, build_model("mobilenetv1_100", pretrained=None, verbose=False),
                    (32, 32), 0.2)  # fmt: skip
    run = tmp_path / "run"
    train = ["train", "--finetune", str(base), "--data", str(data), "--out", str(run),
             "--epochs", "1", "--batch-size", "4", "--threads", "1", "--workers", "0",
             "--no-channels-last"]  # fmt: skip
    assert main(train) == 0, capsys.readouterr().err
    out = tmp_path / "export"
    assert main(["export", str(run), "--out", str(out)]) == 0, capsys.readouterr().err
    clf = OnnxClassifier(out / "model.onnx")
    probs = clf.predict(np.zeros((240, 320, 3), np.uint8))
    assert probs.shape == (3,) and probs.sum() == pytest.approx(1.0, abs=1e-5)


def test_the_yaw_takes_the_lens_at_the_frames_size(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Without CameraInfo the configured camera's fx at its own size (twice the frames')
    # would about halve the yaw of the stream's d: the lens is scaled to the frame.
    bag = record(tmp_path / "field.bag", camera_info=False)
    data = tmp_path / "field_set"
    assert main(["autolabel", "--recording", str(bag), "--out", str(data), "--no-progress"]) == 0
    capsys.readouterr()
    samples = read_manifest(data)
    assert [s.label for s in samples] == ["center"] * 4 + ["left"] * 4 + ["right"] * 4
    for s in samples:
        truth = {"center": 0.0, "left": 25.0, "right": -25.0}[s.label]
        # d measured at this lens lies a little short at 25 deg (22.2); the unscaled fx
        # would give half of it (11.5)
        assert s.yaw_deg is not None and abs(s.yaw_deg - truth) < 4.0


def test_autolabel_recording_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):  # argparse: one of --recording, --vineyard is required
        main(["autolabel", "--out", str(tmp_path / "d")])
    assert "one of the arguments --recording --vineyard is required" in capsys.readouterr().err
    missing = tmp_path / "none.bag"
    assert main(["autolabel", "--recording", str(missing), "--out", str(tmp_path / "d")]) == 1
    assert str(missing) in capsys.readouterr().err
    assert main(["autolabel", "--vineyard", "x", "--out", str(tmp_path / "d")]) == 1
    assert capsys.readouterr().err == "ERROR: --vineyard needs --frames N\n"
