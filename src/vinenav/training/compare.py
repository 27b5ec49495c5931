"""The paper's Table 3: parameters, GFLOPs and accuracy of several trunks on one split.

GFLOPs are counted by ``torch.utils.flop_counter.FlopCounterMode`` for one image
(a multiply-add counts as 2 FLOPs). Parameters include batch-norm running statistics,
as Keras (and so the paper) counts them. Accuracy comes from training each network with
the same TrainConfig on the same split and evaluating the test split; networks that
are not trained get no accuracy (never an invented one).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import torch

from vinenav.errors import ConfigError
from vinenav.io.outputs import write_text
from vinenav.training.models import ARCHS, build_model, count_parameters
from vinenav.training.train import TrainConfig


def gflops(model: torch.nn.Module, input_size: Sequence[int]) -> float:
    """FLOPs of one forward pass on a 1 x 3 x H x W input, in units of 1e9."""
    from torch.utils.flop_counter import FlopCounterMode

    model.eval()
    counter = FlopCounterMode(display=False)
    with counter, torch.no_grad():
        model(torch.zeros(1, 3, int(input_size[0]), int(input_size[1])))
    return counter.get_total_flops() / 1e9


def measure(arch: str, input_size: Sequence[int]) -> dict[str, Any]:
    model = build_model(arch, verbose=False)
    return {
        "arch": arch,
        "parameters": count_parameters(model),
        "gflops": gflops(model, input_size),
        "input_size": [int(v) for v in input_size],
    }


def compare(
    archs: Sequence[str],
    base: TrainConfig,
    out: str | Path,
    train_models: bool = True,
    weights: Mapping[str, str] | None = None,
) -> list[dict[str, Any]]:
    """One row per arch; trains into ``out/ARCH`` and evaluates its test split when
    ``train_models``. ``weights`` maps an arch to its --pretrained value (default:
    'imagenet' for efficientnet_lite0, whose weights are offline, else 'none')."""
    from vinenav.training.evaluate import evaluate
    from vinenav.training.train import train

    unknown = [a for a in archs if a not in ARCHS]
    if unknown:
        raise ConfigError(f"unknown architecture {unknown[0]!r} (choose from: {', '.join(ARCHS)})")
    if train_models and not base.data:
        raise ConfigError("training for the comparison needs a data set", key="data")
    out = Path(out)
    rows = []
    for arch in archs:
        row = measure(arch, base.input_size)
        if train_models:
            pre = (weights or {}).get(arch, "imagenet" if arch == "efficientnet_lite0" else "none")
            cfg = replace(base, arch=arch, pretrained=pre, out=str(out / arch))
            metrics = train(cfg)
            result = evaluate(out / arch, base.data, "test", out / arch / "eval")
            row.update(
                pretrained=pre,
                epochs=cfg.epochs,
                accuracy=result["report"]["accuracy"],
                macro_f1=result["report"]["macro avg"]["f1"],
                test_n=result["n"],
                train_seconds=metrics["train_seconds"],
            )
        rows.append(row)
        out.mkdir(parents=True, exist_ok=True)
        # Temporary names, then renames (vinenav.io.outputs); `vinenav compare` claimed them.
        write_text(out / "compare.json", json.dumps(rows, indent=2), overwrite=True)
    write_text(out / "compare.md", table_markdown(rows), overwrite=True)
    return rows


def table_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    lines = [
        "| network | parameters | GFLOPs | input | start | epochs | accuracy | macro f1 |",
        "|---|---:|---:|---|---|---:|---:|---:|",
    ]
    for r in rows:
        size = "x".join(str(v) for v in r["input_size"])
        acc = f"{r['accuracy']:.4f}" if "accuracy" in r else "not trained"
        f1 = f"{r['macro_f1']:.4f}" if "macro_f1" in r else "-"
        lines.append(
            f"| {r['arch']} | {r['parameters']:,} | {r['gflops']:.3f} | {size} | "
            f"{r.get('pretrained', '-')} | {r.get('epochs', '-')} | {acc} | {f1} |"
        )
    return "\n".join(lines) + "\n"
