"""The JSON sidecar that travels with every ONNX model (``NAME.onnx`` + ``NAME.json``).

It carries what inference needs to feed the graph the same input as training
(size, mean, std, class order) plus provenance (precision, pruning, quantisation, parity,
the training configuration). :class:`Sidecar` is its closed key set, validated by
:func:`vinenav.config.from_mapping` like every configuration (docs/CONTRACTS.md lists the
keys). numpy/stdlib only: the runtime reads it.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vinenav.config import from_mapping, spec, to_mapping
from vinenav.core.types import LABELS
from vinenav.errors import ConfigError, ModelError
from vinenav.io.outputs import write_text

PRECISIONS: tuple[str, ...] = ("fp32", "fp16", "int8")
OUTPUTS: tuple[str, ...] = ("logits", "probabilities")
REQUIRED_KEYS: tuple[str, ...] = ("labels", "input_size", "mean", "std")
#: Largest graph input side: the CNN runs on small frames (120 x 160, 224 x 224); a 2000 x 2000
#: sidecar on a dynamic-size graph took 231 MB per frame.
MAX_INPUT_SIDE_PX = 1024
#: Sane per-channel statistics on preprocessing's 0-1 scale (pixels are divided by 255 first):
#: a mean is a pixel value, so within [0, 1]; a std below 1e-3 blows noise up 1000-fold; 0-255
#: statistics (mean 123.7, std 58.4) are the usual scale mistake and fall outside.
MEAN_RANGE: tuple[float, float] = (0.0, 1.0)
STD_RANGE: tuple[float, float] = (1e-3, 10.0)
_SHA256 = re.compile(r"^[0-9a-f]{64}$")


@dataclass(frozen=True)
class Parity:
    """How closely the graph reproduces its reference on held-out inputs."""

    reference: str = spec("", "what it was compared with: 'torch fp32' or 'onnx fp32'")
    max_abs_diff: float = spec(0.0, "largest absolute logit difference", ge=0.0)
    class_agreement: float = spec(1.0, "share of inputs with the same top class", ge=0.0, le=1.0)
    n: int = spec(0, "inputs compared", ge=0)
    tolerance: float | None = spec(None, "the export's bound on max_abs_diff")
    logit_scale: float | None = spec(None, "largest reference logit (the bound is relative)")
    max_rel_diff: float | None = spec(None, "max_abs_diff / logit_scale")


@dataclass(frozen=True)
class Quantization:
    """How an INT8 graph was quantised (ONNX Runtime static quantisation)."""

    format: str = spec("QDQ", "ONNX quantisation format")
    per_channel: bool = spec(True, "per-channel weight scales")
    activations: str = spec("uint8", "activation type")
    weights: str = spec("int8", "weight type")
    calibration_images: int = spec(0, "images the activation ranges were calibrated on", ge=0)
    calibration_method: str = spec(
        "minmax", "calibration method", choices=("minmax", "percentile", "entropy")
    )
    kept_fp32: tuple[str, ...] = spec((), "nodes left in float")


def _record(help: str) -> Any:
    """A free-form JSON object field (read-only once validated)."""
    return field(default_factory=dict, metadata={"help": help})


@dataclass(frozen=True)
class Sidecar:
    """Everything a model file says about itself; the key set is closed."""

    labels: tuple[str, ...] = spec(LABELS, "class order of the graph's output (= LABELS)")
    input_size: tuple[int, int] = spec((224, 224), "graph input [height, width] in pixels")
    mean: tuple[float, float, float] = spec((0.485, 0.456, 0.406), "per-channel mean (RGB, 0-1)")
    std: tuple[float, float, float] = spec((0.229, 0.224, 0.225), "per-channel std (RGB, 0-1)")
    arch: str = spec("unknown", "timm architecture name")
    precision: str = spec("fp32", "weights and activations", choices=PRECISIONS)
    output: str = spec(
        "logits", "what the graph returns (the runtime applies softmax to logits)", choices=OUTPUTS
    )
    temperature: float = spec(
        1.0,
        "the runtime divides the class logits by it before the softmax (temperature scaling, "
        "fitted at export on held-out frames; 1: uncalibrated)",
        gt=0.0,
        le=1000.0,
    )
    bearing_output: str = spec(
        "",
        "name of the graph output with the row bearing in rad (N x 1; REP 103: > 0 when the row "
        "runs left of the optical axis); '' when the model gives no heading",
    )
    pruned_ratio: float = spec(0.0, "share of channels removed (0: not pruned)", ge=0.0, lt=1.0)
    mirror_average: bool = spec(False, "the graph averages each frame with its mirror image")
    opset: int = spec(0, "ONNX opset of the export (0: not recorded)", ge=0)
    data_hash: str = spec("", "hash of the training data set's manifest and images")
    parity: Parity | None = spec(None, "agreement with the reference model")
    quantization: Quantization | None = spec(None, "INT8 only: how it was quantised")
    training: Mapping[str, Any] = _record(
        "the resolved training configuration (vinenav.training.train.TrainConfig's keys)"
    )
    pruning: Mapping[str, Any] = _record("pruned models: what pruning removed and the fine-tune")
    metrics: Mapping[str, Any] = _record("the checkpoint's metrics.json")
    sha256: str = spec("", "sha256 of NAME.onnx (hex), checked at load; empty: not recorded")

    def __post_init__(self) -> None:
        if tuple(self.labels) != LABELS:
            raise ConfigError(f"must be {list(LABELS)}, got {list(self.labels)}", key="labels")
        if min(self.input_size) <= 0:
            raise ConfigError(f"{list(self.input_size)} must be positive", key="input_size")
        if max(self.input_size) > MAX_INPUT_SIDE_PX:
            raise ConfigError(
                f"{list(self.input_size)}: each side must be at most {MAX_INPUT_SIDE_PX} pixels",
                key="input_size",
            )
        for name in ("mean", "std"):
            if not all(math.isfinite(v) for v in getattr(self, name)):
                raise ConfigError(f"{list(getattr(self, name))} must be finite", key=name)
        if min(self.std) <= 0.0:
            raise ConfigError(f"{list(self.std)} must be positive", key="std")
        for name, (low, high) in (("mean", MEAN_RANGE), ("std", STD_RANGE)):
            values = getattr(self, name)
            if not all(low <= v <= high for v in values):
                raise ConfigError(
                    f"{list(values)} must each lie in [{low:g}, {high:g}] (the 0-1 pixel scale: "
                    "preprocessing divides by 255 first)",
                    key=name,
                )
        if self.sha256 and not _SHA256.match(self.sha256):
            raise ConfigError(
                f"{self.sha256!r} is not a sha256 (64 lowercase hex digits)", key="sha256"
            )

    def to_json(self) -> dict[str, Any]:
        """A plain JSON object (what :func:`write_sidecar` stores); unset keys left out."""
        plain: dict[str, Any] = json.loads(json.dumps(to_mapping(self), default=_jsonable))
        return _without_none(plain)


def _without_none(obj: dict[str, Any]) -> dict[str, Any]:
    """Leave out unset keys (None, and the optional records when empty)."""
    return {
        k: _without_none(v) if k in ("parity", "quantization") else v
        for k, v in obj.items()
        if v is not None
        and not (k in ("pruning", "metrics") and v == {})
        and not (k in ("sha256", "bearing_output") and v == "")
        and not (k == "temperature" and v == 1.0)
    }


def sidecar_path(model_path: str | Path) -> Path:
    """``model.onnx`` -> ``model.json`` (same folder, same stem)."""
    return Path(model_path).with_suffix(".json")


def validate_sidecar(data: Any, where: str | Path = "sidecar") -> Sidecar:
    """Check a sidecar mapping and return it as a :class:`Sidecar` (defaults filled in).

    ``where`` names the file in error messages.
    """
    where = str(where)
    if isinstance(data, Sidecar):
        return data
    if not isinstance(data, Mapping):
        raise ModelError(f"{where}: sidecar must be a JSON object, got {type(data).__name__}")
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise ModelError(f"{where}: sidecar lacks the key(s) {', '.join(missing)}")
    try:
        # Plain JSON values first: numpy scalars and paths from a training config are stored
        # as numbers and strings, and the loader then checks them like any other value.
        plain = json.loads(json.dumps(dict(data), default=_jsonable))
        return from_mapping(Sidecar, plain)
    except ConfigError as exc:
        raise ModelError(f"{where}: {exc}") from exc


def read_sidecar(model_path: str | Path) -> Sidecar:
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


def file_sha256(path: str | Path) -> str:
    """The sha256 (hex) of the file at ``path``."""
    h = hashlib.sha256()
    with Path(path).open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_sidecar(model_path: str | Path, data: Sidecar | Mapping[str, Any]) -> Path:
    """Validate ``data`` and write it next to ``model_path``; returns the sidecar's path.

    When the model file exists its sha256 is recorded (replacing any given one, e.g. the
    source model's in a quantised copy), so write the model first."""
    path = sidecar_path(model_path)
    clean = validate_sidecar(data, path).to_json()
    if Path(model_path).is_file():
        clean["sha256"] = file_sha256(model_path)
    # Temporary name, then rename (vinenav.io.outputs): a crash never leaves half a sidecar.
    write_text(path, json.dumps(clean, indent=2, sort_keys=True) + "\n", overwrite=True)
    return path


def _jsonable(value: Any) -> Any:
    # numpy scalars / paths in the training config: store them as plain values.
    if hasattr(value, "item"):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, (set, frozenset, tuple)):
        return list(value)
    if isinstance(value, Mapping):  # the read-only records of a validated Sidecar
        return dict(value)
    raise TypeError(f"cannot store {type(value).__name__} in a sidecar")
