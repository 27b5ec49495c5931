"""What to unfreeze, chosen on held-out visual families (issue 11): one training run per
freeze depth, each evaluated on families no training or epoch choice ever sees.

``vinenav experiment freeze RUN_DIR`` (:func:`summarise`) reads, for every sub-folder
``RUN_DIR/freeze_N`` (N as ``vinenav train --freeze-blocks`` takes it: -1 the whole trunk, 0
nothing frozen), the run's ``metrics.json`` (its best validation accuracy, on the training
domain) and the ``vinenav evaluate --json`` reports ``heldout_FAMILY.json`` in it, and writes
``RUN_DIR/freeze.json``: per depth the validation accuracy, each family's accuracy and class
recalls, and their mean; ``choice`` is the depth with the best mean held-out accuracy (a tie
goes to the more frozen depth, which trains faster), ``choice_by_val`` the depth the training
domain's validation split would have picked, for comparison. Every depth must have been
measured on the same families. An existing ``freeze.json`` is replaced only with
``overwrite`` (``--overwrite``).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from vinenav.errors import DatasetError
from vinenav.experiments.field_report import accuracy, read_report, recall
from vinenav.io.outputs import claim_output, write_text

_RUN = re.compile(r"freeze_(-?\d+)")
_HELD_OUT = re.compile(r"heldout_(.+)\.json")


def frozen_rank(depth: int) -> float:
    """Orders depths from least to most frozen: -1 (the whole trunk) is the most."""
    return float("inf") if depth < 0 else float(depth)


#: What the summary takes from a run's metrics.json.
METRICS_KEYS: tuple[str, ...] = ("val_accuracy", "best_epoch", "train_seconds")
METRICS_KEYS += ("trainable_parameters", "train_samples")


def _depth_row(folder: Path) -> dict[str, Any]:
    metrics_path = folder / "metrics.json"
    if not metrics_path.exists():
        raise FileNotFoundError(f"{metrics_path}: no training metrics (vinenav train --out)")
    metrics = read_report(metrics_path, METRICS_KEYS, "vinenav train's metrics")
    families: dict[str, Any] = {}
    for path in sorted(folder.glob("heldout_*.json")):
        match = _HELD_OUT.fullmatch(path.name)
        assert match is not None
        report = read_report(path, ("n", "confusion"), "a 'vinenav evaluate --json' report")
        families[match.group(1)] = {
            "n": report["n"],
            "accuracy": accuracy(report["confusion"]),
            "recall": recall(report["confusion"]),
        }
    if not families:
        raise FileNotFoundError(f"{folder}: no heldout_FAMILY.json (vinenav evaluate --json)")
    mean = sum(f["accuracy"] for f in families.values()) / len(families)
    return {
        "val_accuracy": float(metrics["val_accuracy"]),
        "best_epoch": int(metrics["best_epoch"]),
        "epochs": len(metrics.get("history", [])),
        "train_seconds": float(metrics["train_seconds"]),
        "trainable_parameters": int(metrics["trainable_parameters"]),
        "train_samples": int(metrics["train_samples"]),
        "held_out": families,
        "held_out_mean_accuracy": mean,
    }


def run_folders(run_dir: str | Path) -> dict[int, Path]:
    """The ``freeze_N`` folders in ``run_dir`` by depth N (none when it is not a folder)."""
    run = Path(run_dir)
    folders = {}
    for folder in run.iterdir() if run.is_dir() else ():
        match = _RUN.fullmatch(folder.name)
        if match and folder.is_dir():
            folders[int(match.group(1))] = folder
    return folders


def summarise(run_dir: str | Path, overwrite: bool = False) -> dict[str, Any]:
    """The sweep's table and choice (see the module docstring); writes RUN_DIR/freeze.json
    (an existing one only with ``overwrite``)."""
    run = Path(run_dir)
    if not run.is_dir():
        raise FileNotFoundError(f"{run}: no such folder (RUN_DIR holds the freeze_N runs)")
    folders = run_folders(run)
    if len(folders) < 2:
        raise FileNotFoundError(f"{run}: needs at least two freeze_N run folders to compare")
    target = claim_output(run / "freeze.json", overwrite=overwrite, inputs=folders.values())
    depths = sorted(folders, key=frozen_rank, reverse=True)  # most frozen first
    rows = {n: _depth_row(folders[n]) for n in depths}
    names = {n: sorted(r["held_out"]) for n, r in rows.items()}
    first = names[depths[0]]
    for n in depths[1:]:
        if names[n] != first:
            raise DatasetError(
                f"{folders[n]}: held-out families {names[n]} differ from "
                f"{folders[depths[0]]}'s {first}; every depth needs the same ones"
            )
    # max() keeps the first of equals: depths run most frozen first, so a tie stays frozen.
    choice = max(depths, key=lambda n: rows[n]["held_out_mean_accuracy"])
    by_val = max(depths, key=lambda n: rows[n]["val_accuracy"])
    out: dict[str, Any] = {
        "held_out_families": first,
        "depths": {str(n): rows[n] for n in depths},
        "choice": choice,
        "choice_by_val": by_val,
        "agree": choice == by_val,
    }
    write_text(target, json.dumps(out, indent=2) + "\n", overwrite=overwrite)
    return out
