"""Explainability of the shipped ONNX model through ONNX Runtime (no torch)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from vinenav.cli.main import main
from vinenav.cnn.runtime import load_classifier
from vinenav.datasets.proxy import ProxyScene, render
from vinenav.viz.explain import feature_maps, occlusion


@pytest.fixture(scope="module")
def frame() -> np.ndarray:
    return render(ProxyScene(yaw_deg=20.0, seed=9), (120, 160))


def test_occlusion_maps_of_the_bundled_model(frame: np.ndarray) -> None:
    clf = load_classifier("default")
    assert clf is not None
    occ = occlusion(clf, frame, patch_px=40, stride_px=40)
    assert occ.maps.shape == (3, 120, 160)
    assert occ.probabilities == pytest.approx(clf.predict(frame), abs=1e-6)
    # Probabilities sum to 1 with and without the patch, so the drops cancel over classes.
    assert np.abs(occ.maps.sum(axis=0)).max() < 1e-5
    # A 40 px patch at stride 40 on 120 x 160: 3 x 4 blocks, each constant.
    block = occ.maps[:, :40, :40]
    assert np.allclose(block, block[:, :1, :1])


def test_feature_maps_at_three_depths(frame: np.ndarray) -> None:
    clf = load_classifier("default")
    assert clf is not None
    maps = feature_maps(clf, frame)
    # EfficientNet-Lite0 on 120 x 160: stride 2 after the stem (32 channels), 1280 channels
    # at stride 32 before pooling (ceil(120 / 32) x ceil(160 / 32) = 4 x 5).
    assert list(maps) == ["first", "middle", "last"]
    assert maps["first"].shape == (32, 60, 80)
    assert maps["last"].shape == (1280, 4, 5)
    # The file on disk is untouched: the outputs were added to a copy in memory.
    assert load_classifier("default") is not None


def test_explain_cli_on_the_shipped_model(
    tmp_path: Path, frame: np.ndarray, capsys: pytest.CaptureFixture[str]
) -> None:
    photo = tmp_path / "mine" / "row.jpg"
    photo.parent.mkdir()
    cv2.imwrite(str(photo), frame[:, :, ::-1])
    out = tmp_path / "x"
    argv = ["explain", "default", str(photo), "--out", str(out), "--channels", "4"]
    assert main(argv) == 0, capsys.readouterr().err
    for name in ("mine_row_occlusion.png", "mine_row_features.png"):
        assert cv2.imread(str(out / name)) is not None
    capsys.readouterr()
    assert main(argv) == 1  # the output rule: kept unless --overwrite
    assert "pass --overwrite to replace it" in capsys.readouterr().err
    assert main([*argv, "--overwrite"]) == 0
    assert main(["explain", "none", str(photo)]) == 1
    assert capsys.readouterr().err.endswith(
        "ERROR: model 'none': nothing to explain (name 'default' or a path)\n"
    )
