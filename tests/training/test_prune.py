"""Structured channel pruning: fewer parameters, still runs, exports, fine-tunes."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from torch import nn

from vinenav.cnn.runtime import OnnxClassifier
from vinenav.datasets.layout import Sample, write_manifest
from vinenav.training.export import export_onnx
from vinenav.training.prune import (
    PruneError,
    count_macs_params,
    fine_tune,
    prune_channels,
    recalibrate_bn,
)

pytestmark = pytest.mark.train
torch.set_num_threads(1)


def separable_cnn() -> nn.Module:
    torch.manual_seed(0)
    return nn.Sequential(
        nn.Conv2d(3, 16, 3, padding=1, bias=False),
        nn.BatchNorm2d(16),
        nn.ReLU(),
        nn.Conv2d(16, 16, 3, padding=1, groups=16, bias=False),  # depthwise: coupled to 16
        nn.BatchNorm2d(16),
        nn.ReLU(),
        nn.Conv2d(16, 32, 1, bias=False),
        nn.BatchNorm2d(32),
        nn.ReLU(),
        nn.AdaptiveAvgPool2d(1),
        nn.Flatten(),
        nn.Linear(32, 3),
    ).eval()


def test_pruning_halves_channels_and_parameters() -> None:
    model = separable_cnn()
    info = prune_channels(model, 0.5, (16, 16), round_to=1)
    # before: 3*16*9 + 32 + 16*9 + 32 + 16*32 + 64 + (32*3 + 3) = 1315
    # after:  3*8*9  + 16 + 8*9  + 16 + 8*16  + 32 + (16*3 + 3) = 531
    assert info["params_before"] == 1315
    assert info["params_after"] == 531
    assert info["macs_reduction"] > 0.5
    assert model[0].out_channels == 8
    assert model[3].groups == 8
    assert model[6].out_channels == 16
    assert model[-1].out_features == 3  # the class layer is kept whole
    assert model(torch.zeros(2, 3, 16, 16)).shape == (2, 3)


def test_pruned_model_exports_and_runs(tmp_path: Path) -> None:
    model = separable_cnn()
    prune_channels(model, 0.25, (16, 16))
    side = export_onnx(model, tmp_path / "p.onnx", (16, 16), {"arch": "sep", "pruned_ratio": 0.25})
    assert side.pruned_ratio == 0.25
    assert side.parity is not None and side.parity.max_abs_diff <= 1e-4
    assert OnnxClassifier(tmp_path / "p.onnx").predict(np.zeros((16, 16, 3), np.uint8)).shape == (
        3,
    )


def test_count_macs_of_a_single_conv() -> None:
    conv = nn.Sequential(nn.Conv2d(3, 4, 1, bias=False), nn.Flatten(), nn.Linear(4 * 8 * 8, 3))
    macs, params = count_macs_params(conv, (8, 8))
    # conv: 8*8 positions x 4 outputs x 3 inputs = 768; linear: 256 x 3 = 768 (+3 bias adds)
    assert params == 12 + 256 * 3 + 3
    assert 768 + 768 <= macs <= 768 + 768 + 3


def test_prune_errors(tmp_path: Path) -> None:
    with pytest.raises(PruneError, match=r"pruning ratio must be in \(0, 1\), got 1.0"):
        prune_channels(separable_cnn(), 1.0, (16, 16))
    no_head = nn.Sequential(nn.Conv2d(3, 4, 3), nn.Flatten(), nn.Linear(4 * 14 * 14, 5))
    with pytest.raises(PruneError, match=r"no final nn.Linear with 3 outputs"):
        prune_channels(no_head, 0.5, (16, 16))
    with pytest.raises(
        PruneError, match=r"steps >= 0, batch_size >= 1 and bn_batches >= 0, got -1"
    ):
        fine_tune(separable_cnn(), tmp_path, (32, 32), [0.5] * 3, [0.25] * 3, steps=-1)
    with pytest.raises(PruneError, match=r"freeze needs a VineNet"):
        data = make_stripes(tmp_path / "d", 2)
        fine_tune(separable_cnn(), data, (32, 32), [0.5] * 3, [0.25] * 3, 1, 2, freeze=2)


def make_stripes(root: Path, per_class: int = 8) -> Path:
    rng = np.random.default_rng(0)
    samples = []
    for label, x0 in (("left", 0), ("center", 12), ("right", 24)):
        (root / label).mkdir(parents=True)
        for i in range(per_class):
            img = rng.integers(0, 60, (36, 36, 3), dtype=np.uint8)
            img[:, x0 : x0 + 12] = 220
            rel = f"{label}/{i}.png"
            cv2.imwrite(str(root / rel), img)
            samples.append(Sample(rel, label, "sim", split="train"))
    write_manifest(root, samples)
    return root


def test_fine_tune_lowers_the_loss(tmp_path: Path) -> None:
    data = make_stripes(tmp_path / "d")
    model = nn.Sequential(
        nn.Conv2d(3, 16, 3, padding=1),
        nn.BatchNorm2d(16),
        nn.ReLU(),
        nn.AdaptiveAvgPool2d((1, 3)),
        nn.Flatten(),
        nn.Linear(48, 3),
    )
    prune_channels(model, 0.5, (32, 32), round_to=1)
    info = fine_tune(
        model,
        data,
        (32, 32),
        [0.5] * 3,
        [0.25] * 3,
        steps=30,
        batch_size=8,
        lr=1e-2,
        progress=False,
        bn_batches=2,
    )
    assert info["steps"] == 30
    assert info["bn_batches"] == 2
    assert info["images"] == 240
    assert info["loss_last"] < info["loss_first"]
    assert not model.training


def test_recalibrate_bn_sets_the_batch_statistics() -> None:
    model = nn.Sequential(nn.BatchNorm2d(2)).eval()
    a = torch.zeros(4, 2, 3, 3)
    a[:, 0] = 2.0  # channel 0: mean 2 (then 4 below), channel 1: 0
    b = torch.zeros(4, 2, 3, 3)
    b[:, 0] = 4.0
    assert recalibrate_bn(model, iter([a, b])) == 2
    bn = model[0]
    # cumulative average of the two batch means: (2 + 4) / 2 = 3 and 0
    torch.testing.assert_close(bn.running_mean, torch.tensor([3.0, 0.0]))
    # unbiased batch variances are 0 within each batch
    torch.testing.assert_close(bn.running_var, torch.tensor([0.0, 0.0]))
    assert bn.momentum == 0.1
    assert not model.training


def test_statistics_only_fine_tune_changes_no_weight(tmp_path: Path) -> None:
    data = make_stripes(tmp_path / "d", 4)
    model = separable_cnn()
    prune_channels(model, 0.5, (32, 32), round_to=1)
    before = model[0].weight.detach().clone()
    info = fine_tune(
        model, data, (32, 32), [0.5] * 3, [0.25] * 3, steps=0, batch_size=4, progress=False
    )
    assert info["steps"] == 0 and info["bn_batches"] == 8
    torch.testing.assert_close(model[0].weight, before)
    assert not torch.allclose(model[1].running_mean, torch.zeros(8))
