"""The depth path's stages give the values they gave before they were made faster.

``data/depth_reference.json`` holds, for frames rendered here (``tmp_path``) from
:mod:`vinenav.synthetic.scenes`, what the obstacle check, the lane estimate, the ground fit
and :meth:`Planner.step` (depth and dual mode, frame after frame) returned when it was
recorded (the commit that recorded it, and every later one that changed a value on purpose,
says so). Integer outputs (pixel counts, reasons, stops) must be equal, floats equal to
1e-9. Re-record after an intended change, and read the diff, with
``PYTHONPATH=src python tests/core/test_depth_reference.py --record``.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vinenav.core.camera import CameraMount, frame_intrinsics, scaled
from vinenav.core.ground import GroundFit, fit_ground
from vinenav.core.lane import estimate_lane
from vinenav.core.obstacle import check_obstacle
from vinenav.core.planner import Planner
from vinenav.core.settings import VinenavConfig
from vinenav.synthetic.scenes import RowScene, render

DATA = Path(__file__).parent / "data" / "depth_reference.json"
CFG = VinenavConfig()
INTR = frame_intrinsics(CFG.camera)

#: Scenes covering what the stages branch on: mounts (height, pitch, roll), offset and yaw,
#: obstacles near and far, holes, invalid pixels, speckle, noise, washout, sky, low canopy.
SCENES: tuple[RowScene, ...] = (
    RowScene(),
    RowScene(camera_height_m=0.45, noise_k=0.01, invalid_fraction=0.03),
    RowScene(lateral_offset_m=0.3, yaw_deg=12.0, sky="far", noise_k=0.01),
    RowScene(lateral_offset_m=-0.35, yaw_deg=-18.0, beyond="far", holes=5),
    RowScene(camera_height_m=0.35, pitch_deg=-5.0, noise_k=0.01),
    RowScene(camera_height_m=0.55, pitch_deg=5.0, roll_deg=3.0, noise_k=0.01),
    RowScene(camera_height_m=0.9, pitch_deg=-8.0, roll_deg=-4.0, speckle_fraction=0.01),
    RowScene(camera_height_m=1.2, canopy_height_m=0.8, sky="far"),
    RowScene(obstacle_m=(0.0, 0.6, 0.4, 0.5), noise_k=0.01),
    RowScene(obstacle_m=(0.1, 0.7, 0.2, 0.25), camera_height_m=0.4, pitch_deg=-3.0),
    RowScene(obstacle_m=(-0.2, 1.5, 0.5, 1.0), lateral_offset_m=0.1),
    RowScene(obstacle_m=(0.0, 0.5, 0.3, 0.2), camera_height_m=0.35, pitch_deg=4.0),
    RowScene(washout=0.5, washout_keep=0.1, noise_k=0.01),
    RowScene(washout=0.3, washout_at="row_end", sky="far"),
    RowScene(invalid_fraction=0.6),
    RowScene(row_end_m=6.0, beyond="far", holes=10, hole_size_m=(0.5, 1.0)),
    RowScene(row_spacing_m=1.8, canopy_thickness_m=0.4, yaw_deg=20.0, noise_k=0.02),
    RowScene(row_spacing_m=3.5, lateral_offset_m=0.5, yaw_deg=-10.0, speckle_fraction=0.03),
)

#: Mounts the stages are asked about beside the configured one (the tracker moves it).
MOUNTS: tuple[CameraMount, ...] = (
    CFG.camera.mount,
    CameraMount(height_m=0.5),
    CameraMount(height_m=0.35, pitch_deg=-5.0, roll_deg=2.5),
    CameraMount(height_m=0.6, pitch_deg=4.0, roll_deg=-3.0),
)


def _frames() -> list[np.ndarray]:
    return [render(scene, INTR, 100 + i)[0] for i, scene in enumerate(SCENES)]


def _half(depth: np.ndarray) -> np.ndarray:
    """The frame at half size (another size: the stages cache per frame size)."""
    return np.ascontiguousarray(depth[::2, ::2])


def _lane(depth: np.ndarray, mount: CameraMount, intr: Any) -> list[float | None] | None:
    lane = estimate_lane(depth, CFG.lane, intr, mount)
    if lane is None:
        return None
    return [lane.left_m, lane.right_m, lane.range_m, lane.slope]


def _ground(depth: np.ndarray, intr: Any) -> list[float] | str:
    fit = fit_ground(depth, intr, CFG.camera.mount, CFG.camera.mount_estimate, _rng())
    if isinstance(fit, GroundFit):
        return [fit.height_m, fit.pitch_deg, fit.roll_deg, float(fit.inliers)]
    return fit


def _rng() -> np.random.Generator:
    return np.random.default_rng(0)


def _commands(frames: list[np.ndarray], mode: str, every_n: int) -> list[list[Any]]:
    """Planner.step frame after frame (20 Hz stamps), each frame twice in a row for the
    second half (the frozen-camera check sees the repeats), then one frame five times."""
    estimate = replace(CFG.camera.mount_estimate, every_n_frames=every_n)
    cfg = replace(
        CFG,
        planner=replace(CFG.planner, mode=mode, max_frozen_s=0.12),
        camera=replace(CFG.camera, mount_estimate=estimate),
    )
    planner = Planner(cfg)
    half = len(frames) // 2
    sequence = frames[:half] + [f for f in frames[half:] for _ in range(2)] + [frames[0]] * 5
    out = []
    for i, depth in enumerate(sequence):
        cmd = planner.step(depth, stamp_s=0.05 * i)
        mount = None if cmd.mount is None else cmd.mount.as_dict()
        out.append(
            [cmd.linear_m_s, cmd.angular_rad_s, cmd.source.value, cmd.reason, cmd.d_px, mount]
        )
    return out


def record(frames: list[np.ndarray]) -> dict[str, Any]:
    """Every stage's output on ``frames`` (and on each frame at half size)."""
    half_intr = scaled(INTR, 320, 240)
    out: dict[str, Any] = {"obstacle": [], "lane": [], "ground": []}
    for depth in frames:
        small = _half(depth)
        out["obstacle"].append(
            [list(check_obstacle(depth, CFG.obstacle, INTR, m)) for m in MOUNTS]
            + [list(check_obstacle(small, CFG.obstacle, half_intr, m)) for m in MOUNTS]
        )
        out["lane"].append(
            [_lane(depth, m, INTR) for m in MOUNTS] + [_lane(small, m, half_intr) for m in MOUNTS]
        )
        out["ground"].append([_ground(depth, INTR), _ground(small, half_intr)])
    out["depth_mode"] = _commands(frames, "depth", 15)
    out["dual_mode_fit_every_frame"] = _commands(frames, "dual", 1)
    return out


def _same(got: Any, want: Any, where: str) -> None:
    if isinstance(want, float) and isinstance(got, float | int) and not isinstance(got, bool):
        assert math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-9), f"{where}: {got} != {want}"
    elif isinstance(want, list) and isinstance(got, list | tuple):
        assert len(got) == len(want), f"{where}: {len(got)} entries, recorded {len(want)}"
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            _same(g, w, f"{where}[{i}]")
    elif isinstance(want, dict) and isinstance(got, dict):
        assert got.keys() == want.keys(), f"{where}: keys {sorted(got)} != {sorted(want)}"
        for key in want:
            _same(got[key], want[key], f"{where}.{key}")
    else:
        assert got == want, f"{where}: {got!r} != {want!r}"


@pytest.fixture(scope="module")
def now() -> dict[str, Any]:
    return json.loads(json.dumps(record(_frames())))


@pytest.fixture(scope="module")
def recorded() -> dict[str, Any]:
    return json.loads(DATA.read_text())


@pytest.mark.parametrize(
    "stage", ["obstacle", "lane", "ground", "depth_mode", "dual_mode_fit_every_frame"]
)
def test_stage_gives_the_recorded_values(
    stage: str, now: dict[str, Any], recorded: dict[str, Any]
) -> None:
    _same(now[stage], recorded[stage], stage)


def test_the_reference_covers_stops_and_windows(recorded: dict[str, Any]) -> None:
    # The scenes exercise both outcomes of every stage (else the comparison proves little).
    counts = [c for row in recorded["obstacle"] for _, c in row]
    assert any(s for row in recorded["obstacle"] for s, _ in row)
    assert any(not s for row in recorded["obstacle"] for s, _ in row) and max(counts) > 1000
    lanes = [lane for row in recorded["lane"] for lane in row]
    assert any(lane is None for lane in lanes) and any(lane and lane[3] for lane in lanes)
    fits = [g for row in recorded["ground"] for g in row]
    assert any(isinstance(g, str) for g in fits) and any(isinstance(g, list) for g in fits)
    reasons = {c[3].split(";")[0] for c in recorded["depth_mode"]}
    assert {"obstacle", "window found"} <= reasons and any("frozen" in r for r in reasons)
    assert any(c[5]["estimated"] for c in recorded["dual_mode_fit_every_frame"])


if __name__ == "__main__" and sys.argv[1:] == ["--record"]:
    DATA.parent.mkdir(exist_ok=True)
    DATA.write_text(json.dumps(record(_frames()), indent=0) + "\n")
    print(f"wrote {DATA}")
