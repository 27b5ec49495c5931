"""The pipeline section's worst-case frame: the depth layer fails, the CNN decides."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vinenav.bench.pipeline import worst_case_frames
from vinenav.cnn.runtime import OnnxClassifier
from vinenav.core.planner import Planner
from vinenav.core.settings import VinenavConfig


def test_worst_case_frame_falls_back_to_the_cnn(confident_model: Path) -> None:
    planner = Planner(VinenavConfig(), OnnxClassifier(confident_model))
    depth, rgb, reason = worst_case_frames(planner)
    assert depth.shape == (480, 640) and depth.dtype == np.uint16
    assert rgb.shape == (480, 640, 3) and rgb.dtype == np.uint8
    cmd = planner.step(depth, rgb)
    assert cmd.probabilities is not None  # the classifier decided
    assert "cnn" in reason and "cnn" in cmd.reason


def test_worst_case_stages_put_the_time_in_the_backup(confident_model: Path) -> None:
    from vinenav.bench.pipeline import worst_case_stages
    from vinenav.core.stages import STAGES

    planner = Planner(VinenavConfig(), OnnxClassifier(confident_model))
    depth, rgb, _ = worst_case_frames(planner)
    stages = worst_case_stages(planner, depth, rgb, 5)
    assert set(stages) == set(STAGES)
    # The depth layer failed: no window, no lane term; the classifier ran.
    assert stages["law_lane"] == 0.0 and stages["backup"] > 0.0
    assert planner.stage_clock is None  # the clock is taken off again
