"""Reduced-precision variants of an fp32 ONNX model: FP16 and INT8 (static, QDQ).

ONNX -> ONNX, no torch: the inputs for calibration and agreement checks are data-set
images read through :mod:`vinenav.datasets.layout` and the shared :func:`preprocess`, so the
quantiser sees exactly what the robot feeds the model.
"""

from __future__ import annotations

import tempfile
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vinenav.cnn.preprocess import preprocess
from vinenav.cnn.runtime import onnx_logits
from vinenav.cnn.sidecar import Parity, Quantization, Sidecar, read_sidecar, write_sidecar
from vinenav.core.types import LABELS
from vinenav.datasets.layout import is_ood, random_split, read_manifest
from vinenav.errors import QuantizeError
from vinenav.io.outputs import atomic_output

CALIBRATION_METHODS: tuple[str, ...] = ("minmax", "percentile", "entropy")
#: Op types left in float by default: the fully connected head (see quantize_int8).
KEEP_FP32_OPS: tuple[str, ...] = ("Gemm", "MatMul")


def load_images(
    data_dir: str | Path,
    split: str,
    n: int,
    size_hw: tuple[int, int] | list[int],
    mean: list[float],
    std: list[float],
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``n`` preprocessed images of ``split`` (random, seeded) and their class indices.

    A manifest without splits is split 70/15/15 with ``seed`` (as training does).
    """
    root = Path(data_dir)
    samples = read_manifest(root)
    if samples and all(s.split == "" for s in samples):
        samples = random_split(samples, seed)
    # Out-of-distribution frames have no class: calibration and temperature use row frames.
    chosen = [s for s in samples if s.split == split and not is_ood(s)]
    if not chosen:
        raise QuantizeError(f"{root}: no '{split}' images in the manifest")
    rng = np.random.default_rng(seed)
    pick = rng.permutation(len(chosen))[: max(1, n)]
    xs, ys = [], []
    for i in sorted(int(j) for j in pick):
        s = chosen[i]
        bgr = cv2.imread(str(root / s.path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise QuantizeError(f"{root / s.path}: cannot read image")
        xs.append(preprocess(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), size_hw, mean, std)[0])
        ys.append(LABELS.index(s.label))
    return np.stack(xs).astype(np.float32), np.asarray(ys, np.int64)


def agreement(reference: np.ndarray, other: np.ndarray) -> dict[str, Any]:
    """Max absolute logit difference and top-class agreement of two N x K outputs."""
    diff = float(np.max(np.abs(reference.astype(np.float64) - other.astype(np.float64))))
    agree = float(np.mean(reference.argmax(axis=1) == other.argmax(axis=1)))
    return {"max_abs_diff": diff, "class_agreement": agree, "n": int(reference.shape[0])}


def _check_src(src: Path) -> Sidecar:
    if not src.is_file():
        raise QuantizeError(f"{src}: model file not found")
    side = read_sidecar(src)
    if side.precision != "fp32":
        raise QuantizeError(f"{src}: expected an fp32 model, its sidecar says {side.precision}")
    return side


def convert_fp16(src: str | Path, dst: str | Path, check_inputs: np.ndarray) -> Sidecar:
    """fp32 -> fp16 weights and activations, fp32 input/output kept (drop-in replacement)."""
    import onnx
    from onnxconverter_common import float16

    src, dst = Path(src), Path(dst)
    side = _check_src(src)
    model = onnx.load(str(src))
    with warnings.catch_warnings():
        # "number truncated to 1e-07": tiny weights flush to fp16's smallest normal; expected.
        warnings.simplefilter("ignore", UserWarning)
        half = float16.convert_float_to_float16(model, keep_io_types=True)
    # Temporary name, then rename (the output rule: `vinenav export` claimed dst up front).
    with atomic_output(dst, overwrite=True) as temporary:
        onnx.save(half, str(temporary))
    parity = agreement(onnx_logits(src, check_inputs), onnx_logits(dst, check_inputs))
    write_sidecar(
        dst, replace(side, precision="fp16", parity=Parity(**parity, reference="onnx fp32"))
    )
    return read_sidecar(dst)


class _Batches:
    """onnxruntime's CalibrationDataReader protocol over an N x 3 x H x W array."""

    def __init__(self, name: str, x: np.ndarray) -> None:
        self.name = name
        self.x = x
        self._it: Iterator[int] = iter(range(x.shape[0]))

    def get_next(self) -> dict[str, np.ndarray] | None:
        i = next(self._it, None)
        return None if i is None else {self.name: self.x[i : i + 1]}

    def rewind(self) -> None:
        self._it = iter(range(self.x.shape[0]))


def quantize_int8(
    src: str | Path,
    dst: str | Path,
    calibration: np.ndarray,
    check_inputs: np.ndarray,
    per_channel: bool = True,
    method: str = "minmax",
    keep_fp32: Sequence[str] = KEEP_FP32_OPS,
) -> Sidecar:
    """Static INT8 quantisation (QDQ, per-channel s8 weights, u8 activations) of ``src``.

    u8 activations x s8 weights is the combination x86 CPUs run fastest (VNNI/AVX2).
    Nodes of the ``keep_fp32`` op types stay float: the fully connected head is < 0.5 %
    of the compute but carries the widest range (a trained net's logits reach hundreds;
    quantising it cost 3.5 accuracy points on data/synth, keeping it float none). Everything
    from the global pooling on stays float too (:func:`strip_qdq_after_head`), so a
    mirror-averaging graph is exactly mirror-symmetric; ``kept_fp32`` lists those nodes.
    The sidecar records the calibration set size and the class agreement with fp32.
    """
    import onnx
    import onnxruntime as ort
    from onnxruntime.quantization import (
        CalibrationMethod,
        QuantFormat,
        QuantType,
        quantize_static,
    )
    from onnxruntime.quantization.shape_inference import quant_pre_process

    src, dst = Path(src), Path(dst)
    side = _check_src(src)
    if method not in CALIBRATION_METHODS:
        raise QuantizeError(
            f"calibration method {method!r} is not one of {', '.join(CALIBRATION_METHODS)}"
        )
    if calibration.ndim != 4 or calibration.shape[0] < 1:
        raise QuantizeError(f"calibration needs N x 3 x H x W images, got {calibration.shape}")
    methods = {
        "minmax": CalibrationMethod.MinMax,
        "percentile": CalibrationMethod.Percentile,
        "entropy": CalibrationMethod.Entropy,
    }
    name = ort.InferenceSession(str(src), providers=["CPUExecutionProvider"]).get_inputs()[0].name
    with tempfile.TemporaryDirectory(prefix="vinenav-quant-") as tmp:
        pre = Path(tmp) / "pre.onnx"
        # Folds constants and infers shapes so every Conv/MatMul gets a QDQ pair.
        quant_pre_process(str(src), str(pre), skip_symbolic_shape=True)
        pre_model = onnx.load(str(pre))
        # The head and every node after it (mirror average, classes, bearing) stay float: no
        # quantised weights or activations there (strip_qdq_after_head removes what is left).
        keep = [n.name for n in pre_model.graph.node if n.op_type in keep_fp32]
        keep += [n for n in float_nodes_after_head(pre_model, keep_fp32) if n not in keep]
        raw = Path(tmp) / "int8.onnx"
        quantize_static(
            str(pre),
            str(raw),
            _Batches(name, calibration.astype(np.float32)),
            quant_format=QuantFormat.QDQ,
            per_channel=per_channel,
            activation_type=QuantType.QUInt8,
            weight_type=QuantType.QInt8,
            calibrate_method=methods[method],
            nodes_to_exclude=keep,
        )
        # The head and everything after it (the mirror average) in float: exact symmetry.
        quantised = onnx.load(str(raw))
        strip_qdq_after_head(quantised, keep_fp32)
        keep = float_nodes_after_head(quantised, keep_fp32)
        # Temporary name, then rename (the output rule: `vinenav export` claimed dst up front).
        with atomic_output(dst, overwrite=True) as temporary:
            onnx.save(quantised, str(temporary))
    parity = agreement(onnx_logits(src, check_inputs), onnx_logits(dst, check_inputs))
    write_sidecar(
        dst,
        replace(
            side,
            precision="int8",
            parity=Parity(**parity, reference="onnx fp32"),
            quantization=Quantization(
                format="QDQ",
                per_channel=per_channel,
                activations="uint8",
                weights="int8",
                calibration_images=int(calibration.shape[0]),
                calibration_method=method,
                kept_fp32=tuple(keep),
            ),
        ),
    )
    return read_sidecar(dst)


#: Ops between the trunk's last quantised activation and the head: where float begins.
POOLING_OPS: tuple[str, ...] = ("GlobalAveragePool", "ReduceMean", "Flatten", "Reshape", "Squeeze")


def _float_region(graph: Any, keep_fp32: Sequence[str]) -> set[str]:
    """Names of the tensors that must stay float: the output of the global pooling that feeds
    the first kept-float node (the head), and every tensor computed from it."""
    producer = {out: n for n in graph.node for out in n.output}
    heads = [n for n in graph.node if n.op_type in keep_fp32]
    if not heads:
        return set()
    # Walk up from the head's input through QDQ and pooling/reshaping ops to the pooling's
    # output: the head's input (the pooled features) is then float as well.
    start = heads[0].input[0]
    seeds = {start}
    node = producer.get(start)
    while node is not None and node.op_type in ("QuantizeLinear", "DequantizeLinear", *POOLING_OPS):
        if node.op_type in POOLING_OPS:
            seeds.add(node.output[0])
        if node.op_type in ("GlobalAveragePool", "ReduceMean"):
            break
        node = producer.get(node.input[0])
    region = set(seeds)
    changed = True
    while changed:  # forward closure (graph.node is topologically sorted, one pass suffices)
        changed = False
        for n in graph.node:
            if any(i in region for i in n.input) and not set(n.output) <= region:
                region.update(n.output)
                changed = True
    return region


def strip_qdq_after_head(model: Any, keep_fp32: Sequence[str] = KEEP_FP32_OPS) -> list[str]:
    """Remove every QuantizeLinear -> DequantizeLinear pair on a tensor from the global pooling
    onwards (the head's input, the head, the mirror branches, their average), in place.

    ONNX Runtime's quantiser leaves the Gemm head float but puts QDQ pairs on the ops after it
    (the mirror-average's Slice/Gather/Add): that rounds the logits in steps of ~0.6, so mirror
    images no longer give mirrored scores and near-ties become exact ties. Returns the names
    of the removed nodes.
    """
    graph = model.graph
    region = _float_region(graph, keep_fp32)
    consumers: dict[str, list[Any]] = {}
    for n in graph.node:
        for i in n.input:
            consumers.setdefault(i, []).append(n)
    outputs = {o.name for o in graph.output}
    rename: dict[str, str] = {}  # a DQ's output -> the float tensor it stood for
    keep_name: dict[str, str] = {}  # a float tensor -> the graph output name it becomes
    removed: list[Any] = []
    for q in graph.node:
        if q.op_type != "QuantizeLinear" or q.input[0] not in region:
            continue
        dqs = consumers.get(q.output[0], [])
        if not dqs or any(d.op_type != "DequantizeLinear" for d in dqs):
            continue  # a quantised tensor some integer op reads: not a plain QDQ pair
        removed.append(q)
        for d in dqs:
            removed.append(d)
            if d.output[0] in outputs:  # the pair ends the graph: its producer takes the name
                keep_name[q.input[0]] = d.output[0]
            else:
                rename[d.output[0]] = q.input[0]
    if not removed:
        return []
    rename = {k: keep_name.get(v, v) for k, v in rename.items()}
    for n in graph.node:
        for k, name in enumerate(n.input):
            if name in rename:
                n.input[k] = rename[name]
            elif name in keep_name:
                n.input[k] = keep_name[name]
        for k, name in enumerate(n.output):
            if name in keep_name:
                n.output[k] = keep_name[name]
    names = [n.name for n in removed]
    gone = {id(n) for n in removed}
    kept = [n for n in graph.node if id(n) not in gone]
    del graph.node[:]
    graph.node.extend(kept)
    # Scales and zero points only those pairs used.
    used = {i for n in graph.node for i in n.input}
    inits = [t for t in graph.initializer if t.name in used]
    del graph.initializer[:]
    graph.initializer.extend(inits)
    return names


def float_nodes_after_head(model: Any, keep_fp32: Sequence[str] = KEEP_FP32_OPS) -> list[str]:
    """The compute nodes (not Q/DQ) that read float tensors from the pooling onwards."""
    region = _float_region(model.graph, keep_fp32)
    return [
        n.name
        for n in model.graph.node
        if n.op_type not in ("QuantizeLinear", "DequantizeLinear")
        and any(i in region for i in n.input)
    ]
