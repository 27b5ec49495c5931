"""Offline ImageNet weights for EfficientNet-Lite0 and user weight files."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from vinenav.cnn.preprocess import preprocess
from vinenav.training.weights import (
    WeightsError,
    lite0_imagenet_state,
    lite0_weight_file,
    load_pretrained,
    load_trunk_file,
)

pytestmark = pytest.mark.train
torch.set_num_threads(1)


def test_lite0_weights_classify_imagenet_samples() -> None:
    import timm
    from skimage import data

    net = timm.create_model("efficientnet_lite0", pretrained=False)
    state = lite0_imagenet_state(net)
    assert len(state) == 296
    net.load_state_dict(state)
    net.eval()
    with torch.no_grad():
        cat = net(torch.from_numpy(preprocess(data.chelsea(), (224, 224)))).argmax(1).item()
        coffee = net(torch.from_numpy(preprocess(data.coffee(), (224, 224)))).argmax(1).item()
    assert cat == 285  # Egyptian cat
    assert coffee == 967  # espresso


def test_lite0_weights_found_in_site_packages() -> None:
    path = lite0_weight_file()
    assert path.name.startswith("efficientnet-lite0-") and path.suffix == ".pth"
    assert "site-packages" in str(path)


def test_shape_mismatch_is_refused() -> None:
    import timm

    wrong = timm.create_model("efficientnet_b0", pretrained=False, num_classes=0)
    with pytest.raises(WeightsError, match="cannot map onto|has shape"):
        lite0_imagenet_state(wrong)


def test_trunk_file_round_trip_and_errors(tmp_path: Path) -> None:
    import timm
    from safetensors.torch import save_file

    donor = timm.create_model("mobilenetv2_100", pretrained=False, num_classes=0)
    save_file(
        {k: v.contiguous() for k, v in donor.state_dict().items()}, str(tmp_path / "w.safetensors")
    )
    trunk = timm.create_model("mobilenetv2_100", pretrained=False, num_classes=0)
    assert load_pretrained(trunk, "mobilenetv2_100", tmp_path / "w.safetensors").startswith(
        "weights from"
    )
    assert torch.equal(trunk.conv_stem.weight, donor.conv_stem.weight)
    with pytest.raises(WeightsError, match="weight file not found"):
        load_trunk_file(trunk, tmp_path / "nope.safetensors")
    other = timm.create_model("mobilenetv1_100", pretrained=False, num_classes=0)
    with pytest.raises(WeightsError, match="has shape|tensors are missing"):
        load_trunk_file(other, tmp_path / "w.safetensors")
    torch.save({"x": 1}, tmp_path / "bad.pth")
    with pytest.raises(WeightsError, match="not a state dict of tensors"):
        load_trunk_file(trunk, tmp_path / "bad.pth")
