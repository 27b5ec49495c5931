"""The robot-side path (planner + ONNX model) must not import torch.

Checked in a fresh interpreter, because this test process may already hold torch.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from importlib.util import find_spec
from pathlib import Path

import onnx
import pytest
from onnx import TensorProto, helper

from vinenav.core.types import LABELS


def tiny_model(path: Path) -> Path:
    graph = helper.make_graph(
        [helper.make_node("ReduceMean", ["input"], ["logits"], axes=[2, 3], keepdims=0)],
        "tiny",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, 8, 8])],
        [helper.make_tensor_value_info("logits", TensorProto.FLOAT, [1, 3])],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, str(path))
    side = {"labels": list(LABELS), "input_size": [8, 8], "mean": [0, 0, 0], "std": [1, 1, 1]}
    path.with_suffix(".json").write_text(json.dumps(side), encoding="utf-8")
    return path


def run_isolated(code: str) -> str:
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_runtime_classifier_imports_no_torch(tmp_path: Path) -> None:
    model = tiny_model(tmp_path / "m.onnx")
    out = run_isolated(
        f"""
        import sys
        import numpy as np
        from vinenav.cnn.runtime import OnnxClassifier, load_classifier
        clf = load_classifier({str(model)!r})
        p = clf.predict(np.full((8, 8, 3), 255, np.uint8))
        print(round(float(p.sum()), 4), "onnxruntime" in sys.modules, "torch" in sys.modules)
        """
    )
    assert out == "1.0 True False"


@pytest.mark.skipif(find_spec("vinenav.core.planner") is None, reason="planner not built yet")
def test_planner_with_onnx_model_imports_no_torch(tmp_path: Path) -> None:
    model = tiny_model(tmp_path / "m.onnx")
    out = run_isolated(
        f"""
        import sys
        import numpy as np
        from vinenav.core.planner import Planner
        from vinenav.core.settings import VinenavConfig
        from vinenav.cnn.runtime import OnnxClassifier
        planner = Planner(VinenavConfig(), classifier=OnnxClassifier({str(model)!r}))
        cmd = planner.step(np.zeros((48, 64), np.uint16), np.zeros((48, 64, 3), np.uint8))
        print(type(cmd).__name__, "torch" in sys.modules)
        """
    )
    assert out == "Command False"


def test_the_public_face_imports_no_torch(tmp_path: Path) -> None:
    model = tiny_model(tmp_path / "m.onnx")
    out = run_isolated(
        f"""
        import sys
        import numpy as np
        import vinenav
        from vinenav.cnn import load_classifier
        clf = load_classifier({str(model)!r})
        planner = vinenav.Planner(vinenav.VinenavConfig(), classifier=clf)
        cmd = planner.step(np.zeros((48, 64), np.uint16), np.zeros((48, 64, 3), np.uint8))
        print(type(cmd).__name__, "torch" in sys.modules, "mujoco" in sys.modules)
        """
    )
    assert out == "Command False False"
