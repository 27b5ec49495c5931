"""vinenav.factory.create_planner: the one assembly of planner and classifier, and its
three policies for a missing or broken model."""

from __future__ import annotations

import logging
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vinenav.cnn.runtime import DEFAULT_MODEL
from vinenav.cnn.sidecar import ModelError
from vinenav.core.planner import Planner
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import Source
from vinenav.factory import StoppedPlanner, create_planner
from vinenav.synthetic.scenes import RowScene, render


def missing(tmp_path: Path) -> tuple[Path, str]:
    path = tmp_path / "gone.onnx"
    return path, f"model '{path}' unavailable: {path}: model file not found"


def broken(tmp_path: Path) -> tuple[Path, str]:
    """A model file ONNX Runtime cannot parse, with a valid sidecar beside it."""
    path = tmp_path / "broken.onnx"
    path.write_bytes(b"not a model")
    shutil.copy(DEFAULT_MODEL.with_suffix(".json"), path.with_suffix(".json"))
    return path, f"model '{path}' unavailable: {path}: not a loadable ONNX model ("


def frames() -> tuple[np.ndarray, np.ndarray]:
    """A row straight ahead: the depth layer finds its window."""
    return render(RowScene(), VinenavConfig().camera.depth, 0)


@pytest.mark.parametrize("bad", [missing, broken])
def test_stop_keeps_every_command_a_stop_with_the_reason(
    tmp_path: Path, bad: object, caplog: pytest.LogCaptureFixture
) -> None:
    path, reason = bad(tmp_path)  # type: ignore[operator]
    planner = create_planner(VinenavConfig(), path)  # "stop" is the default
    assert isinstance(planner, StoppedPlanner)
    assert planner.model_problem is not None and planner.model_problem.startswith(reason)
    depth, rgb = frames()
    for _ in range(3):
        cmd = planner.step(depth, rgb, stamp_s=0.0)
        assert (cmd.linear_m_s, cmd.angular_rad_s) == (0.0, 0.0)
        assert cmd.source is Source.STOP and cmd.reason == planner.model_problem
    assert f"{planner.model_problem}: the robot stays stopped" in caplog.messages


@pytest.mark.parametrize("bad", [missing, broken])
def test_depth_drives_depth_only_and_says_why(
    tmp_path: Path, bad: object, caplog: pytest.LogCaptureFixture
) -> None:
    path, reason = bad(tmp_path)  # type: ignore[operator]
    with caplog.at_level(logging.WARNING):
        planner = create_planner(VinenavConfig(), path, on_missing_model="depth")
    assert planner.mode == "depth" and planner.classifier is None
    assert planner.model_problem is not None and planner.model_problem.startswith(reason)
    assert f"{planner.model_problem}: the planner drives DEPTH-ONLY" in caplog.messages
    depth, rgb = frames()
    # The same command as a planner configured depth-only from the start.
    reference = Planner(
        replace(VinenavConfig(), planner=replace(VinenavConfig().planner, mode="depth"))
    )
    cmd = planner.step(depth, rgb, stamp_s=0.0)
    assert cmd.source is Source.DEPTH
    assert cmd == replace(reference.step(depth, rgb, stamp_s=0.0), elapsed_s=cmd.elapsed_s)


@pytest.mark.parametrize("bad", [missing, broken])
def test_raise_refuses_with_the_reason(tmp_path: Path, bad: object) -> None:
    path, reason = bad(tmp_path)  # type: ignore[operator]
    with pytest.raises(ModelError) as info:
        create_planner(VinenavConfig(), path, on_missing_model="raise")
    assert str(info.value).startswith(reason)


def test_depth_mode_never_loads_the_model(tmp_path: Path) -> None:
    cfg = replace(VinenavConfig(), planner=replace(VinenavConfig().planner, mode="depth"))
    planner = create_planner(cfg, tmp_path / "gone.onnx", on_missing_model="raise")
    assert type(planner) is Planner and planner.classifier is None
    assert planner.model_problem is None


def test_model_none_in_dual_mode_is_a_choice_in_cnn_mode_a_problem() -> None:
    dual = create_planner(VinenavConfig(), "none", on_missing_model="raise")
    assert dual.mode == "dual" and dual.classifier is None and dual.model_problem is None
    cnn = replace(VinenavConfig(), planner=replace(VinenavConfig().planner, mode="cnn"))
    stopped = create_planner(cnn, "none")
    assert stopped.model_problem == "mode cnn needs a CNN model, and the model is 'none'"
    with pytest.raises(ModelError, match=r"^mode cnn needs a CNN model, and the model is 'none'$"):
        create_planner(cnn, "none", on_missing_model="raise")


def test_the_bundled_model_by_default_and_a_loaded_classifier_as_is() -> None:
    planner = create_planner(VinenavConfig(), on_missing_model="raise")
    assert planner.classifier is not None and planner.model_problem is None
    again = create_planner(VinenavConfig(), planner.classifier, on_missing_model="raise")
    assert again.classifier is planner.classifier


class _OtherLabels:
    """A classifier double: one trained on other classes."""

    labels = ("a", "b", "c")

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        return np.array([1.0, 0.0, 0.0])


def test_a_classifier_the_planner_refuses_falls_to_the_policy() -> None:
    cfg = replace(VinenavConfig(), planner=replace(VinenavConfig().planner, model="other.onnx"))
    planner = create_planner(cfg, loader=lambda _spec: _OtherLabels())
    assert planner.model_problem == (
        "model 'other.onnx' refused: classifier labels ('a', 'b', 'c') differ from "
        "('left', 'center', 'right')"
    )


def test_an_unknown_policy_is_refused() -> None:
    with pytest.raises(ValueError, match=r"on_missing_model 'drive' is not one of"):
        create_planner(VinenavConfig(), on_missing_model="drive")  # type: ignore[arg-type]


@pytest.mark.parametrize("provider", ["cuda", "gpu"])
def test_an_unavailable_execution_provider_stops_with_the_reason(provider: str) -> None:
    """The CPU build of onnxruntime here has no CUDA; 'gpu' is no provider at all: either way
    the planner stays stopped and says which providers this build has (no silent CPU)."""
    import onnxruntime as ort

    config = VinenavConfig()
    config = replace(config, planner=replace(config.planner, providers=(provider,)))
    planner = create_planner(config)
    assert isinstance(planner, StoppedPlanner)
    available = ", ".join(ort.get_available_providers())
    assert planner.model_problem == (
        f"model 'default' unavailable: execution provider {provider!r} is not available in "
        f"this onnxruntime build (available: {available}); install onnxruntime-gpu / "
        "onnxruntime-openvino for CUDA, TensorRT or OpenVINO"
    )
    with pytest.raises(ModelError, match=rf"execution provider '{provider}' is not available"):
        create_planner(config, on_missing_model="raise")


def test_the_configured_threads_reach_onnx_runtime() -> None:
    config = VinenavConfig()
    config = replace(config, planner=replace(config.planner, providers=("cpu",), threads=2))
    planner = create_planner(config, on_missing_model="raise")
    session = planner.classifier._session  # type: ignore[union-attr]
    assert session.get_providers() == ["CPUExecutionProvider"]
    assert session.get_session_options().intra_op_num_threads == 2
