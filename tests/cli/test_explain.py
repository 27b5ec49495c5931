"""``vinenav explain``: Grad-CAM and feature-map PNGs."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from vinenav.cli.main import main
from vinenav.training.explain import feature_maps, gradcam
from vinenav.training.models import build_model, load_checkpoint, save_checkpoint

pytestmark = pytest.mark.train
torch.set_num_threads(1)


def test_explain_writes_pngs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ck = save_checkpoint(
        tmp_path / "m", build_model("mobilenetv1_100", verbose=False), (64, 64), 0.2
    )
    img = np.zeros((48, 64, 3), np.uint8)
    img[:, 40:50] = 255
    cv2.imwrite(str(tmp_path / "frame.png"), img)
    rc = main(
        [
            "explain",
            str(ck),
            str(tmp_path / "frame.png"),
            "--out",
            str(tmp_path / "x"),
            "--channels",
            "4",
        ]
    )
    assert rc == 0, capsys.readouterr().err
    for name in ("frame_gradcam.png", "frame_features.png"):
        assert cv2.imread(str(tmp_path / "x" / f"{tmp_path.name}_{name}")) is not None


def test_maps_have_the_three_depths_shapes(tmp_path: Path) -> None:
    path = save_checkpoint(
        tmp_path / "m", build_model("mobilenetv1_100", verbose=False), (64, 64), 0.2
    )
    ck = load_checkpoint(path)
    rgb = np.random.default_rng(0).integers(0, 255, (64, 64, 3), dtype=np.uint8)
    maps = feature_maps(ck, rgb)
    # stride 2 after the first conv (32 ch), stride 8 midway, stride 32 before pooling
    assert {k: v.shape for k, v in maps.items()} == {
        "first": (32, 32, 32),
        "middle": (256, 8, 8),
        "last": (1024, 2, 2),
    }
    heat, target = gradcam(ck, rgb, target=1)
    assert target == 1 and heat.shape == (64, 64)
    assert heat.min() >= 0.0 and heat.max() <= 1.0


def test_explain_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["explain", str(tmp_path / "m")]) == 1
    assert "no images: name image files or --data DIR" in capsys.readouterr().err
