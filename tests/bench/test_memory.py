"""The runtime memory probe: a fresh interpreter that never loads torch."""

from __future__ import annotations

from pathlib import Path

import pytest

from vinenav.bench.memory import main, runtime_memory


def test_runtime_memory_probe_is_torch_free(confident_model: Path) -> None:
    mem = runtime_memory(confident_model, frames=5)
    assert mem["torch_imported"] is False
    assert mem["frames"] == 5
    # All-zero depth hands every frame to the classifier; on uniform noise the three channel
    # means (and so the logits) are nearly equal, p ~ 1/3 is below min_confidence: a stop.
    assert mem["last_source"] == "stop"
    assert 10.0 < mem["vmrss_mb"] <= mem["peak_rss_mb"]


def test_a_failing_probe_says_why(tmp_path: Path) -> None:
    missing = tmp_path / "nope.onnx"
    with pytest.raises(RuntimeError) as exc:
        runtime_memory(missing, frames=1)
    # The child's last stderr line: the exception, with its module-qualified class name.
    message = str(exc.value)
    assert message.startswith("runtime memory probe failed: vinenav.")
    assert message.endswith(f"ModelError: {missing}: model file not found")


def test_the_probe_wants_two_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["model.onnx"]) == 2
    assert capsys.readouterr().err == "usage: python -m vinenav.bench.memory MODEL FRAMES\n"
