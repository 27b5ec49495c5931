"""Graph surgery on an INT8 model: the head and everything after it back to float.

The bundled model (src/vinenav/assets/models/default.onnx) was quantised before the exporter
kept the mirror average float: ONNX Runtime's quantiser put QuantizeLinear/DequantizeLinear
pairs on the pooled features and on the two mirror branches after the head (scales ~0.74),
rounding the logits in steps of ~0.6. That made mirror images score asymmetrically (up to
0.146 in probability) and left exact left/right ties that argmax resolves to "left". No float
checkpoint of that model survives, so it cannot be re-exported; this script removes those
pairs instead (vinenav.training.quantize.strip_qdq_after_head, the step the exporter now runs
after quantising), lists the float nodes in the sidecar's quantization.kept_fp32, records the
surgery under metrics.graph_surgery and rewrites the sidecar's sha256.

    PYTHONPATH=src .venv/bin/python scripts/strip_head_qdq.py MODEL.onnx OUT.onnx [--overwrite]

OUT is never MODEL (a command never writes its own input): the bundled file was fixed as
``cp default.onnx default.json /tmp/ && ... /tmp/default.onnx src/.../default.onnx --overwrite``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import onnx

from vinenav.cnn.runtime import onnx_logits
from vinenav.cnn.sidecar import read_sidecar, sidecar_path, write_sidecar
from vinenav.training.quantize import float_nodes_after_head, strip_qdq_after_head


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("out")
    ap.add_argument("--overwrite", action="store_true")
    args = ap.parse_args(argv)
    src, dst = Path(args.model), Path(args.out)
    if dst.resolve() == src.resolve():
        print(f"{dst}: the output must not be the input model", file=sys.stderr)
        return 2
    if (dst.exists() or sidecar_path(dst).exists()) and not args.overwrite:
        print(f"{dst}: exists (pass --overwrite)", file=sys.stderr)
        return 2
    side = read_sidecar(src)
    if side.precision != "int8" or side.quantization is None:
        print(f"{src}: not an INT8 model (sidecar says {side.precision})", file=sys.stderr)
        return 2
    model = onnx.load(str(src))
    x = np.random.default_rng(0).standard_normal((16, 3, *side.input_size)).astype(np.float32)
    before = onnx_logits(src, x)
    removed = strip_qdq_after_head(model)
    kept = float_nodes_after_head(model)
    onnx.checker.check_model(model)
    onnx.save(model, str(dst))
    after = onnx_logits(dst, x)
    surgery = {
        "script": "scripts/strip_head_qdq.py",
        "removed_nodes": len(removed),
        "max_abs_logit_change_random_inputs": float(np.max(np.abs(after - before))),
    }
    assert side.quantization is not None
    write_sidecar(
        dst,
        replace(
            side,
            quantization=replace(side.quantization, kept_fp32=tuple(kept)),
            metrics={**dict(side.metrics), "graph_surgery": surgery},
        ),
    )
    print(f"{dst}: removed {len(removed)} Q/DQ nodes; float from the pooling on: {kept}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
