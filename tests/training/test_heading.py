"""Heading bins: the yaw -> bin -> class mapping by hand, the export's classes and bearing,
and a tiny heading model trained, exported (fp32, int8), calibrated and run by the runtime."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from vinenav.config import ConfigError
from vinenav.datasets.layout import read_manifest, write_manifest
from vinenav.training.heading import ClassesAndBearing, HeadingBins

pytestmark = pytest.mark.train
torch.set_num_threads(1)


def test_bins_by_hand() -> None:
    b = HeadingBins()  # 12 bins of 10 deg over -60..60, centre |yaw| < 10
    assert b.n == 12
    assert [b.index(y) for y in (60.0, 55.0, 50.0, 9.9, 0.0, -0.1, -59.0, -75.0)] == [
        0,
        0,
        1,
        5,
        6,
        6,
        11,
        11,
    ]
    assert (b.yaw_deg(0), b.yaw_deg(5), b.yaw_deg(6), b.yaw_deg(11)) == (55.0, 5.0, -5.0, -55.0)
    assert b.groups() == [[0, 1, 2, 3, 4], [5, 6], [7, 8, 9, 10, 11]]
    assert b.names()[:2] == ["yaw+55", "yaw+45"]
    # Mirroring (yaw -> -yaw) reverses the bins.
    for yaw in (3.0, 17.0, 44.0):
        assert b.index(-yaw) == b.n - 1 - b.index(yaw)
    assert HeadingBins(60.0, 5.0, 15.0).groups()[1] == [9, 10, 11, 12, 13, 14]


def test_bin_errors() -> None:
    with pytest.raises(ConfigError, match=r"2 x max_deg \(60.0\) must be a multiple of bin_deg"):
        HeadingBins(60.0, 7.0, 7.0)
    with pytest.raises(ConfigError, match=r"the class boundary \(15.0 deg\) must be a multiple"):
        HeadingBins(60.0, 10.0, 15.0)


def test_classes_and_bearing_by_hand() -> None:
    bins = HeadingBins(20.0, 10.0, 10.0)  # 4 bins: yaw 15, 5, -5, -15 -> left, c, c, right

    class Fixed(torch.nn.Module):
        def forward(self, x: torch.Tensor) -> torch.Tensor:
            return torch.log(torch.tensor([[0.1, 0.2, 0.3, 0.4]])).expand(x.shape[0], 4)

    logits, bearing = ClassesAndBearing(Fixed(), bins)(torch.zeros(2, 3, 4, 4))
    np.testing.assert_allclose(torch.softmax(logits, 1)[0].numpy(), [0.1, 0.5, 0.4], atol=1e-6)
    # bearing = -(0.1 x 15 + 0.2 x 5 - 0.3 x 5 - 0.4 x 15) deg = +5 deg: the row runs left.
    assert float(bearing[0, 0]) == pytest.approx(math.radians(5.0), abs=1e-6)


def with_yaw(root: Path) -> Path:
    """Yaw for the tiny data set's classes: left +30, centre 0, right -30 (+- a few deg)."""
    rng = np.random.default_rng(0)
    mid = {"left": 30.0, "center": 0.0, "right": -30.0}
    samples = [
        replace(s, yaw_deg=round(mid[s.label] + float(rng.uniform(-4, 4)), 3))
        for s in read_manifest(root)
    ]
    write_manifest(root, samples)
    return root


def test_a_heading_model_trains_exports_and_runs(
    tiny_dataset: Callable[..., Path], tmp_path: Path
) -> None:
    from vinenav.cnn.runtime import OnnxClassifier
    from vinenav.training.export import export_checkpoint
    from vinenav.training.models import load_checkpoint
    from vinenav.training.train import load_train_config, train

    data = with_yaw(tiny_dataset(per_class=10))
    cfg = load_train_config(
        None,
        {
            "data": str(data),
            "out": str(tmp_path / "run"),
            "input_size": (48, 48),
            "epochs": 2,
            "batch_size": 8,
            "freeze_blocks": 2,
            "threads": 1,
            "heading": True,
            "mirror": True,
            "mirror_average": True,
        },
    )
    train(cfg)
    ck = load_checkpoint(tmp_path / "run")
    assert ck.model.num_classes == 12 and ck.labels[0] == "yaw+55"
    summary = export_checkpoint(
        tmp_path / "run", tmp_path / "export", int8=True, calib=8, data=data, progress=False
    )
    for row in summary["variants"]:
        assert row["calibration"]["temperature"] > 0
        assert 0.0 <= row["calibration"]["after"]["ece"] <= 1.0
    for name in ("model.onnx", "model_int8.onnx"):
        clf = OnnxClassifier(tmp_path / "export" / name)
        assert clf.has_heading and clf.sidecar.bearing_output == "row_bearing_rad"
        assert (
            clf.sidecar.temperature
            == summary["variants"][0 if name == "model.onnx" else 1]["calibration"]["temperature"]
        )
        rng = np.random.default_rng(1)
        for _ in range(5):
            rgb = rng.integers(0, 256, (48, 48, 3), dtype=np.uint8)
            a, m = clf.infer(rgb), clf.infer(np.ascontiguousarray(rgb[:, ::-1]))
            # Mirror-averaged: exactly mirrored classes and the opposite bearing.
            np.testing.assert_allclose(a.probabilities, m.probabilities[[2, 1, 0]], atol=1e-5)
            assert a.bearing_rad is not None and m.bearing_rad is not None
            assert a.bearing_rad == pytest.approx(-m.bearing_rad, abs=1e-5)
            assert abs(a.bearing_rad) <= math.radians(55.0) + 1e-6
