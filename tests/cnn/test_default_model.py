"""The bundled model itself: exactly mirror-symmetric, no exact ties, float after the head."""

from __future__ import annotations

import numpy as np
import onnx
import pytest

from vinenav.cnn.runtime import DEFAULT_MODEL, OnnxClassifier
from vinenav.cnn.sidecar import read_sidecar

pytestmark = pytest.mark.skipif(not DEFAULT_MODEL.is_file(), reason="no bundled model")

#: left <-> right: the class a mirrored frame must get.
SWAP = [2, 1, 0]


@pytest.fixture(scope="module")
def clf() -> OnnxClassifier:
    return OnnxClassifier(DEFAULT_MODEL)


def random_frames(n: int, seed: int) -> np.ndarray:
    """Random RGB frames at the model's own input size (preprocessing is then per pixel, so
    the mirrored frame's input is exactly the mirrored input)."""
    h, w = read_sidecar(DEFAULT_MODEL).input_size
    return np.random.default_rng(seed).integers(0, 256, (n, h, w, 3), dtype=np.uint8)


def test_mirrored_frames_give_mirrored_outputs(clf: OnnxClassifier) -> None:
    for rgb in random_frames(40, 0):
        p = clf.predict(rgb)
        pm = clf.predict(np.ascontiguousarray(rgb[:, ::-1]))
        np.testing.assert_allclose(p, pm[SWAP], atol=1e-5)
        z, zm = clf.logits(rgb), clf.logits(np.ascontiguousarray(rgb[:, ::-1]))
        np.testing.assert_allclose(z, zm[SWAP], atol=1e-5)


def test_no_exact_ties_on_random_frames(clf: OnnxClassifier) -> None:
    logits = np.stack([clf.logits(rgb) for rgb in random_frames(200, 1)])
    top2 = np.sort(logits, axis=1)[:, -2:]
    assert int(np.sum(top2[:, 0] == top2[:, 1])) == 0
    # float logits: no quantisation grid left on the output (the INT8 head put them on steps).
    assert np.unique(np.round(logits[:, 0], 6)).size == 200


def test_no_quantisation_after_the_head() -> None:
    graph = onnx.load(str(DEFAULT_MODEL)).graph
    names = [n.name for n in graph.node]
    first_gemm = next(i for i, n in enumerate(graph.node) if n.op_type == "Gemm")
    after = [n.op_type for n in graph.node[first_gemm:]]
    assert "QuantizeLinear" not in after and "DequantizeLinear" not in after
    side = read_sidecar(DEFAULT_MODEL)
    assert side.quantization is not None
    assert set(side.quantization.kept_fp32) <= set(names)
    assert "/model/head/head.3/Gemm" in side.quantization.kept_fp32


def test_the_bundled_bearing_is_mirror_antisymmetric(clf: OnnxClassifier) -> None:
    assert clf.has_heading
    for rgb in random_frames(20, 2):
        a, m = clf.infer(rgb), clf.infer(np.ascontiguousarray(rgb[:, ::-1]))
        assert a.bearing_rad is not None and m.bearing_rad is not None
        assert a.bearing_rad == pytest.approx(-m.bearing_rad, abs=1e-5)
