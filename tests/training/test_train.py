"""Training: a tiny run whose loss falls, its outputs, configuration and fine-tuning."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
import torch
import yaml

from vinenav.config import ConfigError
from vinenav.training.models import load_checkpoint
from vinenav.training.train import TrainConfig, load_train_config, train

pytestmark = pytest.mark.train
torch.set_num_threads(1)


def quick(data: Path, out: Path, **kw: object) -> TrainConfig:
    base: dict[str, object] = {
        "data": str(data),
        "out": str(out),
        "input_size": (48, 48),
        "epochs": 4,
        "batch_size": 8,
        "freeze_blocks": 2,
        "threads": 1,
    }
    base.update(kw)
    return load_train_config(None, base)


def test_paper_recipe_defaults() -> None:
    cfg = TrainConfig()
    assert (cfg.epochs, cfg.batch_size, cfg.optimizer) == (6, 64, "rmsprop")
    assert (cfg.arch, cfg.pretrained, cfg.input_size) == (
        "efficientnet_lite0",
        "imagenet",
        (224, 224),
    )
    assert cfg.zoom > 0 and cfg.brightness > 0 and cfg.dropout > 0 and cfg.weight_decay > 0


def test_tiny_run_loss_falls_and_writes_outputs(
    tiny_dataset: Callable[..., Path], tmp_path: Path
) -> None:
    data = tiny_dataset(per_class=10)
    metrics = train(quick(data, tmp_path / "run"))
    history = metrics["history"]
    assert len(history) == 4
    assert history[-1]["train_loss"] < history[0]["train_loss"]
    out = tmp_path / "run"
    for name in ("model.safetensors", "config.yaml", "metrics.json", "history.png"):
        assert (out / name).exists(), name
    saved = json.loads((out / "metrics.json").read_text())
    assert saved["best_epoch"] in (1, 2, 3, 4)
    assert len(saved["data_hash"]) == 64
    ck = load_checkpoint(out)
    assert ck.input_size == (48, 48) and ck.data_hash == saved["data_hash"]
    assert ck.training["epochs"] == 4
    # The resolved config reads back as a TrainConfig.
    again = load_train_config(out / "config.yaml", {})
    assert again == quick(data, out)


def test_mirror_average_and_colour_reach_the_checkpoint(
    tiny_dataset: Callable[..., Path], tmp_path: Path
) -> None:
    data = tiny_dataset(per_class=4)
    train(quick(data, tmp_path / "run", epochs=1, mirror_average=True, colour=0.4, mirror=True))
    ck = load_checkpoint(tmp_path / "run")
    assert ck.model.mirror_average is True
    assert ck.training["colour"] == 0.4


def test_same_seed_same_model(tiny_dataset: Callable[..., Path], tmp_path: Path) -> None:
    data = tiny_dataset(per_class=4)
    a = train(quick(data, tmp_path / "a", epochs=1))
    b = train(quick(data, tmp_path / "b", epochs=1))
    assert a["history"][0]["train_loss"] == b["history"][0]["train_loss"]


def test_finetune_with_replay(tiny_dataset: Callable[..., Path], tmp_path: Path) -> None:
    old = tiny_dataset("old", per_class=6)
    new = tiny_dataset("new", per_class=3, seed=5)
    train(quick(old, tmp_path / "base", epochs=1))
    metrics = train(
        quick(
            new,
            tmp_path / "ft",
            epochs=1,
            finetune=str(tmp_path / "base"),
            replay=str(old),
            replay_share=0.5,
            arch="mobilenetv1_100",
        )
    )
    # new train split: 0.7 * 3 rounds to 2 per class -> 6; replay adds as many old ones
    assert metrics["train_samples"] == 12
    assert metrics["arch"] == "efficientnet_lite0"  # the checkpoint's architecture wins


def test_config_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"^train\.epochs: 0 is below the minimum 1"):
        load_train_config(None, {"epochs": 0})
    with pytest.raises(ConfigError, match=r"^train\.arch: 'vgg' is not one of"):
        load_train_config(None, {"arch": "vgg"})
    (tmp_path / "c.yaml").write_text(yaml.safe_dump({"train": {"learning_rate": 1}}))
    with pytest.raises(ConfigError, match=r"c\.yaml: train\.learning_rate: unknown key"):
        load_train_config(tmp_path / "c.yaml", {})
    # A flat TrainConfig file (keys at the top level) is not a vinenav file.
    (tmp_path / "flat.yaml").write_text(yaml.safe_dump({"epochs": 2}))
    with pytest.raises(ConfigError, match=r"flat\.yaml: epochs: no such section"):
        load_train_config(tmp_path / "flat.yaml", {})
    # Dotted overrides come last and are validated like the file.
    assert load_train_config(None, {"epochs": 3}, [("train.epochs", 4)]).epochs == 4
    with pytest.raises(ConfigError, match=r"input_size.*at least 32 x 32"):
        load_train_config(None, {"input_size": [16, 16]})
    with pytest.raises(
        ConfigError, match=r"^data: no data set given \(a folder with manifest.csv\)$"
    ):
        train(TrainConfig(out=str(tmp_path / "x")))


def test_cached_features_train_only_the_unfrozen_part(
    tiny_dataset: Callable[..., Path], tmp_path: Path
) -> None:
    data = tiny_dataset(per_class=8)
    base = load_checkpoint(_first(data, tmp_path))
    metrics = train(quick(data, tmp_path / "c", epochs=3, freeze_blocks=6, cache_copies=2))
    assert metrics["history"][-1]["train_loss"] < metrics["history"][0]["train_loss"]
    ck = load_checkpoint(tmp_path / "c")
    # Frozen stem is untouched (same ImageNet start); the head has learnt.
    assert torch.equal(ck.model.trunk.conv_stem.weight, base.model.trunk.conv_stem.weight)
    assert not torch.equal(ck.model.head[3].weight, base.model.head[3].weight)


def _first(data: Path, tmp_path: Path) -> Path:
    """The untrained starting point (same seed, so the same head initialisation)."""
    from vinenav.training.models import build_model, save_checkpoint

    torch.manual_seed(0)
    model = build_model("efficientnet_lite0", pretrained="imagenet", verbose=False)
    return save_checkpoint(tmp_path / "start", model, (48, 48), 0.2)


def test_cache_needs_frozen_layers(tiny_dataset: Callable[..., Path], tmp_path: Path) -> None:
    data = tiny_dataset(per_class=2)
    with pytest.raises(ConfigError, match=r"^cache_copies: needs frozen layers"):
        train(quick(data, tmp_path / "c", freeze_blocks=0, cache_copies=1))
