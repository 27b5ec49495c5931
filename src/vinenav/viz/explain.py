"""Explainability for the model that ships: an ONNX graph through ONNX Runtime, no torch.

* **Occlusion sensitivity**: a patch of the preprocessed input is set to the data set's mean
  (zero after normalisation) at every position of a grid; how much each class's probability
  drops there is that class's map (Zeiler & Fergus). It needs nothing but the graph's output,
  so it works on INT8 and FP16 models alike.
* **Feature maps**: a copy of the model, in memory, with three intermediate tensors added as
  graph outputs (the first convolution, one midway, the last 4-D tensor before pooling),
  run once; the file on disk is never changed.

Grad-CAM needs gradients, so float weights; it stays with :mod:`vinenav.training.explain`
for torch checkpoints.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.cnn.preprocess import resize_rgb
from vinenav.cnn.runtime import OnnxClassifier
from vinenav.core.types import LABELS


@dataclass(frozen=True)
class Occlusion:
    """Per-class probability drop maps (K x H x W at the input size) and the clean output."""

    maps: np.ndarray
    probabilities: np.ndarray


def occlusion(
    clf: OnnxClassifier, rgb: np.ndarray, patch_px: int = 0, stride_px: int = 0
) -> Occlusion:
    """Occlusion sensitivity of ``clf`` on ``rgb``; ``patch_px`` defaults to a sixth of the
    input height, ``stride_px`` to half the patch."""
    x = clf.preprocess(rgb)
    h, w = x.shape[2:]
    patch = patch_px or max(4, h // 6)
    stride = stride_px or max(1, patch // 2)
    if patch < 1 or stride < 1:
        raise ValueError(f"patch {patch} and stride {stride} must be positive")
    base = clf.probabilities_from_logits(clf.logits_from_tensor(x)[0])
    drop = np.zeros((len(LABELS), h, w), np.float64)
    hits = np.zeros((h, w), np.float64)
    ys = list(range(0, max(1, h - patch) + 1, stride))
    xs = list(range(0, max(1, w - patch) + 1, stride))
    for y0 in ys:
        for x0 in xs:
            occluded = x.copy()
            occluded[:, :, y0 : y0 + patch, x0 : x0 + patch] = 0.0  # the mean colour
            p = clf.probabilities_from_logits(clf.logits_from_tensor(occluded)[0])
            drop[:, y0 : y0 + patch, x0 : x0 + patch] += (base - p)[:, None, None]
            hits[y0 : y0 + patch, x0 : x0 + patch] += 1.0
    maps = drop / np.maximum(hits, 1.0)
    return Occlusion(maps.astype(np.float32), np.asarray(base, np.float32))


def _activations(model: Any) -> list[tuple[str, int]]:
    """(name, element type) of the activations worth showing, in graph order: every
    convolution's output, then the tensor the global pooling reads (the last feature map).
    Weights (4-D too, in a quantised graph) and the pooled vector are not among them."""
    import onnx

    inferred = onnx.shape_inference.infer_shapes(model)
    info = {v.name: v for v in [*inferred.graph.value_info, *inferred.graph.output]}

    def elem(name: str) -> int:
        v = info.get(name)
        return int(v.type.tensor_type.elem_type) if v is not None else onnx.TensorProto.FLOAT

    out = [(n.output[0], elem(n.output[0])) for n in inferred.graph.node if n.op_type == "Conv"]
    pools = [n for n in inferred.graph.node if n.op_type in ("GlobalAveragePool", "ReduceMean")]
    if pools and pools[0].input[0] not in {name for name, _ in out}:
        out.append((pools[0].input[0], elem(pools[0].input[0])))
    return out


def feature_maps(clf: OnnxClassifier, rgb: np.ndarray) -> dict[str, np.ndarray]:
    """C x h x w activations at three depths of the graph (first, middle, last 4-D tensor),
    for the frame as given (a mirror-averaging graph's second half is its flipped copy)."""
    import onnx
    import onnxruntime as ort

    model = onnx.load(str(clf.path))
    tensors = _activations(model)
    if not tensors:
        raise ValueError(f"{clf.path}: no 4-D intermediate tensor found to show")
    picks = {"first": tensors[0], "middle": tensors[len(tensors) // 2], "last": tensors[-1]}
    for name, elem in picks.values():
        model.graph.output.append(onnx.helper.make_tensor_value_info(name, elem, None))
    opts = ort.SessionOptions()
    opts.log_severity_level = 3
    # No fusions: the added outputs must stay what the graph computes there.
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_DISABLE_ALL
    sess = ort.InferenceSession(model.SerializeToString(), opts, providers=["CPUExecutionProvider"])
    x = clf.preprocess(rgb)
    inp = sess.get_inputs()[0]
    dtype = np.float16 if inp.type == "tensor(float16)" else np.float32
    names = [n for n, _ in picks.values()]
    values = sess.run(names, {inp.name: x.astype(dtype)})
    return {k: np.asarray(v[0], np.float32) for k, v in zip(picks, values, strict=True)}


def explain_onnx(
    clf: OnnxClassifier, rgb: np.ndarray, stem: str, out: Path, channels: int = 8
) -> list[Path]:
    """Writes ``out/STEM_occlusion.png`` (the frame and one overlay per class) and
    ``out/STEM_features.png``; returns their paths. The caller claims them (output rule)."""
    from vinenav.viz.figure import figure

    shown = resize_rgb(rgb, clf.input_size)
    occ = occlusion(clf, rgb)
    probs = occ.probabilities
    occ_path = out / f"{stem}_occlusion.png"
    panels = 1 + len(LABELS)
    scale = float(max(1e-6, np.abs(occ.maps).max()))
    with figure(occ_path, 1, panels, figsize=(3.2 * panels, 3), dpi=100) as (_, axes):
        axes[0].imshow(shown)
        axes[0].set_title(f"{stem}\npredicted {LABELS[int(probs.argmax())]}", fontsize=9)
        for k, label in enumerate(LABELS):
            axes[k + 1].imshow(shown)
            # Red: hiding this region lowers p(label), so the model relies on it.
            axes[k + 1].imshow(occ.maps[k], cmap="bwr", alpha=0.5, vmin=-scale, vmax=scale)
            axes[k + 1].set_title(f"occlusion '{label}' (p={probs[k]:.2f})", fontsize=9)
        for ax in axes:
            ax.axis("off")
    fm_path = plot_feature_maps(feature_maps(clf, rgb), out / f"{stem}_features.png", channels)
    return [occ_path, fm_path]


def plot_feature_maps(maps: dict[str, np.ndarray], path: Path, channels: int) -> Path:
    """One row per feature map (C x H x W), its ``channels`` most active channels across (the
    picture both explain paths write: ONNX here, torch in vinenav.training.explain)."""
    from vinenav.viz.figure import figure

    with figure(path, len(maps), channels, figsize=(1.6 * channels, 1.6 * len(maps)), dpi=100) as (
        _,
        axes,
    ):
        for r, (name, fm) in enumerate(maps.items()):
            # The most active channels say the most.
            order = np.argsort(fm.reshape(fm.shape[0], -1).mean(1))[::-1][:channels]
            for c in range(channels):
                ax = axes[r, c]
                if c < len(order):
                    ax.imshow(fm[order[c]], cmap="viridis")
                ax.axis("off")
            axes[r, 0].set_title(
                f"{name}: {fm.shape[0]}x{fm.shape[1]}x{fm.shape[2]}", fontsize=8, loc="left"
            )
    return path
