"""The simulated camera's one rule: the planner's camera unless the file sets ``sim.camera``."""

from __future__ import annotations

from dataclasses import replace

from vinenav.core.settings import CameraConfig
from vinenav.sim.config import SimConfig, simulated_camera


def test_the_simulated_camera_defaults_to_the_planners() -> None:
    planner = replace(CameraConfig(), max_depth_mm=6000)
    sim, warning = simulated_camera(SimConfig(), planner, sim_camera_given=False)
    assert sim.camera == planner and warning is None


def test_a_given_sim_camera_is_kept_and_a_difference_is_warned_about() -> None:
    planner = CameraConfig()
    own = SimConfig(camera=replace(CameraConfig(), max_depth_mm=7000))
    sim, warning = simulated_camera(own, planner, sim_camera_given=True)
    assert sim.camera.max_depth_mm == 7000
    assert warning == (
        "sim.camera differs from the planner's camera: the simulated sensor is not the one "
        "the planner believes it has"
    )
    same, quiet = simulated_camera(SimConfig(), planner, sim_camera_given=True)
    assert same.camera == planner and quiet is None
