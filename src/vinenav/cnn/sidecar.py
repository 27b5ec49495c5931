"""The JSON sidecar that travels with every ONNX model (``NAME.onnx`` + ``NAME.json``).

It carries what inference needs to feed the graph the same input as training
(size, mean, std, class order) plus provenance (precision, pruning, parity).
The key set is fixed in docs/CONTRACTS.md. numpy/stdlib only: the runtime reads it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from vinenav.core.types import LABELS
from vinenav.errors import ModelError

PRECISIONS: tuple[str, ...] = ("fp32", "fp16", "int8")
OUTPUTS: tuple[str, ...] = ("logits", "probabilities")
REQUIRED_KEYS: tuple[str, ...] = ("labels", "input_size", "mean", "std")


def sidecar_path(model_path: str | Path) -> Path:
    """``model.onnx`` -> ``model.json`` (same folder, same stem)."""
    return Path(model_path).with_suffix(".json")


def _float_list(where: str, key: str, value: Any, n: int) -> list[float]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ModelError(f"{where}: '{key}' must be a list of {n} numbers, got {value!r}")
    out: list[float] = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ModelError(f"{where}: '{key}' must be a list of {n} numbers, got {value!r}")
        out.append(float(v))
    return out


def validate_sidecar(data: Any, where: str | Path = "sidecar") -> dict[str, Any]:
    """Check a sidecar mapping and return a normalised copy (defaults filled in).

    ``where`` names the file in error messages.
    """
    where = str(where)
    if not isinstance(data, Mapping):
        raise ModelError(f"{where}: sidecar must be a JSON object, got {type(data).__name__}")
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise ModelError(f"{where}: sidecar lacks the key(s) {', '.join(missing)}")
    out = dict(data)
    labels = data["labels"]
    if not isinstance(labels, (list, tuple)) or tuple(labels) != LABELS:
        raise ModelError(f"{where}: 'labels' must be {list(LABELS)}, got {labels!r}")
    out["labels"] = list(LABELS)
    size = data["input_size"]
    if (
        not isinstance(size, (list, tuple))
        or len(size) != 2
        or not all(isinstance(s, int) and not isinstance(s, bool) and s > 0 for s in size)
    ):
        raise ModelError(f"{where}: 'input_size' must be [height, width] in pixels, got {size!r}")
    out["input_size"] = [int(size[0]), int(size[1])]
    out["mean"] = _float_list(where, "mean", data["mean"], 3)
    out["std"] = _float_list(where, "std", data["std"], 3)
    if any(s <= 0.0 for s in out["std"]):
        raise ModelError(f"{where}: 'std' must be positive, got {data['std']!r}")
    precision = data.get("precision", "fp32")
    if precision not in PRECISIONS:
        raise ModelError(
            f"{where}: 'precision' must be one of {', '.join(PRECISIONS)}, got {precision!r}"
        )
    out["precision"] = precision
    output = data.get("output", "logits")
    if output not in OUTPUTS:
        raise ModelError(f"{where}: 'output' must be one of {', '.join(OUTPUTS)}, got {output!r}")
    out["output"] = output
    ratio = data.get("pruned_ratio", 0.0)
    if isinstance(ratio, bool) or not isinstance(ratio, (int, float)) or not 0.0 <= ratio < 1.0:
        raise ModelError(f"{where}: 'pruned_ratio' must be a number in [0, 1), got {ratio!r}")
    out["pruned_ratio"] = float(ratio)
    out.setdefault("arch", "unknown")
    out.setdefault("training", {})
    out.setdefault("data_hash", "")
    out.setdefault("parity", {})
    return out


def read_sidecar(model_path: str | Path) -> dict[str, Any]:
    """Read and validate the sidecar of ``model_path``."""
    path = sidecar_path(model_path)
    if not path.is_file():
        raise ModelError(
            f"{path}: sidecar not found (every model needs NAME.json next to NAME.onnx)"
        )
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelError(f"{path}: sidecar is not valid JSON ({exc})") from exc
    return validate_sidecar(data, path)


def write_sidecar(model_path: str | Path, data: Mapping[str, Any]) -> Path:
    """Validate ``data`` and write it next to ``model_path``; returns the sidecar's path."""
    path = sidecar_path(model_path)
    clean = validate_sidecar(data, path)
    path.write_text(json.dumps(clean, indent=2, sort_keys=True, default=_jsonable) + "\n", "utf-8")
    return path


def _jsonable(value: Any) -> Any:
    # numpy scalars / paths in the training config: store them as plain values.
    if hasattr(value, "item"):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, (set, frozenset, tuple)):
        return list(value)
    raise TypeError(f"cannot store {type(value).__name__} in a sidecar")
