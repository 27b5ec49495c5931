"""Outlier exposure: out-of-distribution frames train a uniform target over the classes."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch

from vinenav.datasets.layout import Sample, is_ood
from vinenav.errors import ConfigError
from vinenav.training.data import OOD_LABEL, ImageDataset, Item, OutlierLoss, class_counts, items_of
from vinenav.training.heading import HeadingBins


def with_yaw(root: Path) -> Path:
    """Yaw for the tiny data set's classes: left +30, centre 0, right -30 deg."""
    from dataclasses import replace

    from vinenav.datasets.layout import read_manifest, write_manifest

    mid = {"left": 30.0, "center": 0.0, "right": -30.0}
    write_manifest(root, [replace(s, yaw_deg=mid[s.label]) for s in read_manifest(root)])
    return root


pytestmark = pytest.mark.train


def test_uniform_target_loss_by_hand() -> None:
    three = OutlierLoss([[0], [1], [2]])
    zeros = torch.zeros(2, 3)
    assert float(three(zeros, torch.tensor([OOD_LABEL, OOD_LABEL]))) == pytest.approx(math.log(3))
    # Mixed batch: a known centre frame (CE log 3 at equal logits) and an outlier (log 3).
    assert float(three(zeros, torch.tensor([1, OOD_LABEL]))) == pytest.approx(math.log(3))
    # Bins: left has outputs 0 and 1, centre 2, right 3; equal logits give class
    # probabilities 1/2, 1/4, 1/4: -(log 1/2 + 2 log 1/4) / 3.
    bins = OutlierLoss([[0, 1], [2], [3]])
    expected = -(math.log(0.5) + 2 * math.log(0.25)) / 3
    assert float(bins(torch.zeros(1, 4), torch.tensor([OOD_LABEL]))) == pytest.approx(expected)
    # Known targets alone: plain cross-entropy.
    logits = torch.tensor([[2.0, 0.0, -1.0], [0.5, 0.1, 3.0]])
    y = torch.tensor([0, 2])
    ce = torch.nn.functional.cross_entropy(logits, y)
    assert float(three(logits, y)) == pytest.approx(float(ce))
    with pytest.raises(ConfigError, match="every class needs at least one output"):
        OutlierLoss([[0], []])


def test_the_uniform_target_is_the_minimum_for_an_outlier() -> None:
    loss = OutlierLoss(HeadingBins().groups())
    z = torch.randn(1, 12, requires_grad=True)
    opt = torch.optim.SGD([z], lr=0.5)
    for _ in range(300):
        opt.zero_grad()
        out = loss(z, torch.tensor([OOD_LABEL]))
        out.backward()
        opt.step()
    p = torch.softmax(z.detach(), 1)[0]
    per_class = [float(p[g].sum()) for g in HeadingBins().groups()]
    assert per_class == pytest.approx([1 / 3] * 3, abs=1e-3)
    assert float(out.detach()) == pytest.approx(math.log(3), abs=1e-5)


def test_items_of_gives_outliers_their_label_and_needs_no_yaw(tmp_path: Path) -> None:
    samples = [
        Sample("left/a.png", "left", "sim", yaw_deg=35.0),
        Sample("ood/b.png", "center", "ood", domain="ood-wall"),
    ]
    assert [is_ood(s) for s in samples] == [False, True]
    classes = items_of(tmp_path, samples)
    assert [i.label for i in classes] == [0, OOD_LABEL]
    binned = items_of(tmp_path, samples, HeadingBins())
    assert [i.label for i in binned] == [2, OOD_LABEL]  # 35 deg: bin (60 - 35) // 10
    assert class_counts(classes) == {"left": 1, "center": 0, "right": 0, "ood": 1}


def test_mirroring_keeps_an_outlier_an_outlier(tmp_path: Path) -> None:
    import cv2

    from vinenav.training.data import Augment

    img = np.random.default_rng(0).integers(0, 255, (20, 24, 3), dtype=np.uint8)
    cv2.imwrite(str(tmp_path / "o.png"), img)
    items = [Item(tmp_path / "o.png", OOD_LABEL), Item(tmp_path / "o.png", 0)]
    ds = ImageDataset(items, (16, 16), augment=Augment(0.0, 0.0, mirror=True), n_classes=3)
    # Find an epoch where both are mirrored: the outlier stays -1, left becomes right.
    for epoch in range(20):
        ds.set_epoch(epoch)
        rng_a = np.random.default_rng((0, epoch, 0))
        rng_b = np.random.default_rng((0, epoch, 1))
        if rng_a.random() < 0.5 and rng_b.random() < 0.5:
            assert ds[0][1] == OOD_LABEL and ds[1][1] == 2
            return
    pytest.fail("no epoch mirrored both items")


def test_training_with_outliers_and_evaluating_them_apart(
    tiny_dataset: Callable[..., Path], tmp_path: Path
) -> None:
    import cv2

    from vinenav.datasets.layout import read_manifest, write_manifest
    from vinenav.synthetic.textures import random_texture_image
    from vinenav.training.evaluate import evaluate
    from vinenav.training.train import load_train_config, train

    data = with_yaw(tiny_dataset(per_class=8))
    rng = np.random.default_rng(3)
    (data / "ood").mkdir()
    extra = []
    for i, split in enumerate(["train"] * 6 + ["val", "test", "test"]):
        cv2.imwrite(str(data / f"ood/n{i}.png"), random_texture_image(rng, 48, 48))
        extra.append(Sample(f"ood/n{i}.png", "center", "ood", "ood-noise", split))
    write_manifest(data, [*read_manifest(data), *extra])
    cfg = load_train_config(
        None,
        {
            "data": str(data),
            "out": str(tmp_path / "run"),
            "input_size": (48, 48),
            "epochs": 1,
            "batch_size": 8,
            "freeze_blocks": 2,
            "threads": 1,
            "heading": True,
            "trivial_augment": True,
            "erase": 0.5,
        },
    )
    metrics = train(cfg)
    assert 0.0 <= metrics["history"][0]["val_accuracy"] <= 1.0
    result = evaluate(tmp_path / "run", data, "test", min_confidence=0.0)
    tests = [s for s in read_manifest(data) if s.split == "test"]
    # The table counts the row frames only (classes from the heading bins), the outliers
    # are reported apart: every top probability is >= 0.
    assert result["n"] == sum(1 for s in tests if not is_ood(s))
    assert np.asarray(result["confusion"]).shape == (3, 3)
    assert result["ood"]["n"] == 2 and result["ood"]["share_above_min_confidence"] == 1.0
    assert set(result["ood"]["per_domain"]) == {"ood-noise"}
    strict = evaluate(tmp_path / "run", data, "test", min_confidence=1.0)
    assert strict["ood"]["share_above_min_confidence"] == 0.0
