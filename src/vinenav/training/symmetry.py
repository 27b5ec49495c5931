"""How mirror-symmetric an ONNX model is, and how biased its single pass is.

A mirror-averaging graph (VineNet ``mirror_average``) runs the head on the frame and on its
mirror image and averages the two with left and right swapped. Taking the head's output
before the average gives the single pass on both images from one run, so the single pass's
own left/right bias is measured without a second model: over a frame and its mirror image the
scene's content cancels, and what is left of mean(logit_left - logit_right) is the network's.
ONNX only (no torch): it measures the file that ships.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from vinenav.core.types import LABELS
from vinenav.errors import ModelError

#: Index of each class's mirror image in LABELS order (left <-> right).
MIRROR_INDEX: list[int] = [LABELS.index(c) for c in ("right", "center", "left")]


def head_output_name(model: Any) -> str:
    """The tensor the mirror average reads: the output of the graph's last Gemm/MatMul."""
    heads = [n for n in model.graph.node if n.op_type in ("Gemm", "MatMul")]
    if not heads:
        raise ModelError("the graph has no Gemm/MatMul head")
    return str(heads[-1].output[0])


def single_pass_session(path: str | Path, threads: int = 1) -> Any:
    """An ONNX Runtime session of ``path`` whose output is the head's, before any averaging:
    2N x 3 for a mirror-averaging graph fed N frames (frames first, then their mirrors)."""
    import onnx
    import onnxruntime as ort

    model = onnx.load(str(path))
    name = head_output_name(model)
    del model.graph.output[:]
    model.graph.output.append(onnx.helper.make_empty_tensor_value_info(name))
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.log_severity_level = 3
    return ort.InferenceSession(model.SerializeToString(), opts, providers=["CPUExecutionProvider"])


def _softmax(z: np.ndarray) -> np.ndarray:
    e = np.exp(z - z.max(axis=1, keepdims=True))
    return e / e.sum(axis=1, keepdims=True)


def _shares(classes: np.ndarray) -> dict[str, float]:
    counts = np.bincount(classes, minlength=len(LABELS))
    return {c: float(counts[i] / max(1, classes.size)) for i, c in enumerate(LABELS)}


def _bins_to_classes(both: np.ndarray, training: Any) -> np.ndarray:
    """A heading model's bin logits (N x 2 x K) -> class logits (log-sum-exp of each class's
    bins, as its export does)."""
    from vinenav.training.heading import HeadingBins

    groups = HeadingBins.from_training(training).groups()
    m = both.max(axis=2, keepdims=True)
    e = np.exp(both - m)
    return np.stack([np.log(e[:, :, g].sum(axis=2)) + m[:, :, 0] for g in groups], axis=2)


def symmetry_report(path: str | Path, x: np.ndarray, threads: int = 1) -> dict[str, Any]:
    """Mirror symmetry and single-pass bias of the model at ``path`` on preprocessed frames
    ``x`` (N x 3 x H x W), as a JSON-able dict.

    ``max_mirror_asymmetry``: largest |p(x) - swap(p(flip x))| of the model's probabilities
    (0 for an exactly symmetric graph); ``exact_ties``: frames whose two top logits are equal;
    ``single_pass`` (mirror-averaging graphs only): the head alone, on the frames and their
    mirror images together: class shares, ``mean_logit_left_minus_right`` (0 unbiased,
    > 0 biased to "left") and the share of frames whose single pass and its mirror disagree.
    """
    from vinenav.cnn.runtime import onnx_logits
    from vinenav.cnn.sidecar import read_sidecar

    side = read_sidecar(path)
    x = np.ascontiguousarray(x, dtype=np.float32)
    flipped = np.ascontiguousarray(x[..., ::-1])
    logits = onnx_logits(path, x, threads)
    mirror_logits = onnx_logits(path, flipped, threads)
    p, pm = _softmax(logits.astype(np.float64)), _softmax(mirror_logits.astype(np.float64))
    top2 = np.sort(logits, axis=1)[:, -2:]
    out: dict[str, Any] = {
        "model": str(path),
        "n": int(x.shape[0]),
        "mirror_average": bool(side.mirror_average),
        "max_mirror_asymmetry": float(np.max(np.abs(p - pm[:, MIRROR_INDEX]))),
        "exact_ties": int(np.sum(top2[:, 0] == top2[:, 1])),
        "class_shares": _shares(logits.argmax(axis=1)),
    }
    if side.mirror_average:
        sess = single_pass_session(path, threads)
        name = sess.get_inputs()[0].name
        rows = [np.asarray(sess.run(None, {name: x[i : i + 1]})[0]) for i in range(x.shape[0])]
        both = np.stack(rows).astype(np.float64)  # N x 2 x K: the frame, then its mirror
        if both.shape[1] == 2 and both.shape[2] != len(LABELS) and side.bearing_output:
            both = _bins_to_classes(both, side.training)
        if both.shape[1:] != (2, len(LABELS)):
            raise ModelError(f"{path}: the head gives {both.shape[1:]} per frame, expected 2 x 3")
        single, of_mirror = both[:, 0], both[:, 1]
        l_i, r_i = LABELS.index("left"), LABELS.index("right")
        diff = np.concatenate(
            [single[:, l_i] - single[:, r_i], of_mirror[:, l_i] - of_mirror[:, r_i]]
        )
        cls, cls_m = single.argmax(axis=1), of_mirror.argmax(axis=1)
        out["single_pass"] = {
            "class_shares": _shares(np.concatenate([cls, cls_m])),
            "mean_logit_left_minus_right": float(diff.mean()),
            "mean_prob_left_minus_right": float(
                np.mean(
                    np.concatenate(
                        [
                            _softmax(single)[:, l_i] - _softmax(single)[:, r_i],
                            _softmax(of_mirror)[:, l_i] - _softmax(of_mirror)[:, r_i],
                        ]
                    )
                )
            ),
            "mirror_disagreement": float(np.mean(cls != np.asarray(MIRROR_INDEX)[cls_m])),
        }
    return out
