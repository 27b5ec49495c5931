"""Mirror symmetry and the single pass's bias of an ONNX model, on graphs worked out by hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

from vinenav.training.export import export_onnx
from vinenav.training.symmetry import symmetry_report

pytestmark = pytest.mark.train
SIZE = (8, 8)


class Averaged(nn.Module):
    def __init__(self, inner: nn.Module) -> None:
        super().__init__()
        self.inner = inner

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n = x.shape[0]
        both = self.inner(torch.cat([x, torch.flip(x, dims=[3])]))
        return (both[:n] + both[n:, [2, 1, 0]]) / 2


def biased(bias: tuple[float, float, float]) -> nn.Module:
    """A head that ignores the image: logits = bias."""
    lin = nn.Linear(3, 3)
    with torch.no_grad():
        lin.weight.zero_()
        lin.bias.copy_(torch.tensor(bias))
    return nn.Sequential(nn.AdaptiveAvgPool2d(1), nn.Flatten(), lin)


def test_a_left_biased_single_pass(tmp_path: Path) -> None:
    path = tmp_path / "m.onnx"
    model = Averaged(biased((1.0, 0.0, -1.0))).eval()
    export_onnx(model, path, SIZE, {"arch": "tiny", "mirror_average": True})
    x = np.random.default_rng(0).standard_normal((5, 3, *SIZE)).astype(np.float32)
    out = symmetry_report(path, x)
    # Averaged: (1, 0, -1) and its swap (-1, 0, 1) give (0, 0, 0): every frame an exact tie.
    assert out["exact_ties"] == 5 and out["max_mirror_asymmetry"] == pytest.approx(0.0)
    single = out["single_pass"]
    assert single["class_shares"] == {"left": 1.0, "center": 0.0, "right": 0.0}
    assert single["mean_logit_left_minus_right"] == pytest.approx(2.0)
    e = np.exp([1.0, 0.0, -1.0])
    assert single["mean_prob_left_minus_right"] == pytest.approx((e[0] - e[2]) / e.sum())
    assert single["mirror_disagreement"] == 1.0


def test_an_unaveraged_model_has_no_single_pass_block(tmp_path: Path) -> None:
    path = tmp_path / "m.onnx"
    export_onnx(biased((0.0, 2.0, 0.0)).eval(), path, SIZE, {"arch": "tiny"})
    x = np.zeros((3, 3, *SIZE), np.float32)
    out = symmetry_report(path, x)
    assert (out["n"], out["exact_ties"], out["mirror_average"]) == (3, 0, False)
    assert out["class_shares"]["center"] == 1.0 and "single_pass" not in out
