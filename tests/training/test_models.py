"""The paper's network and the other Table 3 trunks with the paper's head."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest
import torch

from vinenav.training.models import (
    build_model,
    count_parameters,
    feature_layers,
    freeze_blocks,
    load_checkpoint,
    save_checkpoint,
)

pytestmark = pytest.mark.train
torch.set_num_threads(1)


def test_mobilenetv1_matches_the_papers_parameter_count() -> None:
    model = build_model("mobilenetv1_100", verbose=False)
    trunk = sum(p.numel() for p in model.trunk.parameters())
    bn_stats = sum(b.numel() for n, b in model.trunk.named_buffers() if "running_" in n)
    head = [sum(p.numel() for p in layer.parameters()) for layer in model.head]
    assert trunk == 3_206_976
    assert bn_stats == 21_888
    assert head == [262_400, 0, 0, 771]  # 1024*256+256 and 256*3+3
    assert count_parameters(model) == 3_492_035


def test_head_is_dense_256_relu_dropout_dense_3() -> None:
    model = build_model("efficientnet_lite0", dropout=0.3, verbose=False)
    lin1, relu, drop, lin2 = model.head
    assert (lin1.in_features, lin1.out_features) == (1280, 256)
    assert isinstance(relu, torch.nn.ReLU)
    assert drop.p == 0.3
    assert (lin2.in_features, lin2.out_features) == (256, 3)
    model.eval()
    assert model(torch.zeros(2, 3, 64, 64)).shape == (2, 3)


def test_scratch_start_is_said_plainly(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.INFO, logger="vinenav.training.models"):
        build_model("mobilenetv2_100", pretrained=None)
    assert caplog.messages == ["mobilenetv2_100: no pretrained weights, starting from scratch"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"arch": "vgg16"}, "unknown architecture 'vgg16'"),
        ({"dropout": 1.0}, r"dropout must be in \[0, 1\), got 1.0"),
        ({"num_classes": 0}, "num_classes must be at least 1, got 0"),
    ],
)
def test_build_model_errors(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        build_model(verbose=False, **kwargs)  # type: ignore[arg-type]


def test_freeze_blocks_freezes_stem_and_stages_and_keeps_their_bn_in_eval() -> None:
    model = build_model("efficientnet_lite0", verbose=False)
    total = sum(p.numel() for p in model.parameters())
    stem = model.trunk.conv_stem.weight.numel() + 2 * 32  # conv + BN weight and bias
    block0 = sum(p.numel() for p in model.trunk.blocks[0].parameters())
    assert freeze_blocks(model, 1) == total - stem - block0
    model.train()
    assert not model.trunk.bn1.training
    assert model.trunk.blocks[1].training
    assert freeze_blocks(model, -1) == sum(p.numel() for p in model.head.parameters())


def test_feature_layers_are_three_depths() -> None:
    model = build_model("resnet50", verbose=False)
    layers = feature_layers(model)
    assert list(layers) == ["first", "middle", "last"]
    assert layers["middle"] is model.trunk.layer2
    assert layers["last"] is model.trunk.layer4


def test_checkpoint_round_trip(tmp_path: Path) -> None:
    model = build_model("mobilenetv1_100", dropout=0.25, verbose=False).eval()
    path = save_checkpoint(tmp_path / "run", model, (96, 128), 0.25, {"epochs": 2}, "abc")
    assert path == tmp_path / "run" / "model.safetensors"
    ck = load_checkpoint(tmp_path / "run")
    assert (ck.arch, ck.input_size, ck.dropout, ck.data_hash) == (
        "mobilenetv1_100",
        (96, 128),
        0.25,
        "abc",
    )
    assert ck.training == {"epochs": 2}
    assert ck.labels == ("left", "center", "right")
    x = torch.rand(1, 3, 96, 128)
    with torch.no_grad():
        assert torch.equal(model(x), ck.model(x))


def test_checkpoint_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no such checkpoint"):
        load_checkpoint(tmp_path / "missing")
    (tmp_path / "m.pt").write_bytes(b"x")
    with pytest.raises(ValueError, match="pickles are not loaded"):
        load_checkpoint(tmp_path / "m.pt")
    from safetensors.torch import save_file

    save_file({"a": torch.zeros(1)}, str(tmp_path / "other.safetensors"))
    with pytest.raises(ValueError, match="not a vinenav classifier checkpoint"):
        load_checkpoint(tmp_path / "other.safetensors")


def test_mirror_averaged_model_is_exactly_mirror_symmetric(tmp_path: Path) -> None:
    model = build_model("efficientnet_lite0", verbose=False).eval()
    model.mirror_average = True
    x = torch.rand(3, 3, 48, 64)
    with torch.no_grad():
        out = model(x)
        mirrored = model(torch.flip(x, dims=[3]))
        single = model.head(model.trunk(x))
        single_m = model.head(model.trunk(torch.flip(x, dims=[3])))
    # Mirrored frame: left and right swap, centre stays (columns in LABELS order l, c, r).
    torch.testing.assert_close(mirrored, out[:, [2, 1, 0]], atol=1e-5, rtol=0)
    # The average of the frame's and its mirror image's (swapped) logits.
    torch.testing.assert_close(out, (single + single_m[:, [2, 1, 0]]) / 2, atol=1e-5, rtol=0)
    # Training runs one pass (batch of 3 in, 3 out, no averaging).
    model.train()
    assert model(x).shape == (3, 3)
    model.eval()
    save_checkpoint(tmp_path / "run", model, (48, 64), 0.2)
    assert load_checkpoint(tmp_path / "run").model.mirror_average is True


def test_mirror_average_needs_the_three_classes() -> None:
    model = build_model("efficientnet_lite0", num_classes=5, verbose=False)
    with pytest.raises(ValueError, match="mirror averaging needs the 3 classes"):
        model.mirror_average = True
    # Heading bins are ordered left-turned to right-turned: mirroring reverses them.
    model.heading_bins = True
    model.mirror_average = True
    assert model.mirror_order == [4, 3, 2, 1, 0]
