"""The "depth" benchmark section: speed of the planner's depth layer, accuracy of the detector.

Speed: median and p99 time of :meth:`Planner.step` in depth mode (frame check, obstacle check,
detector, control law, lane-centring term, command shaping) on 640 x 480 noisy synthetic
frames, one thread; also without the lane term (the paper's law). Beside the total, a second
pass with a :class:`vinenav.core.stages.StageClock` gives each stage's median (and mean: the
mount estimate fits on every ``every_n_frames``-th frame only), against the stage budgets
(:data:`STAGE_BUDGETS_MS`) that add up to the 2,000 frames/s target. Accuracy: over random
scenes (offset, yaw, sky, row-end distance, holes, invalid pixels, noise), the share of frames
whose window column lies in the lane interval (:func:`lane_interval`), for this detector and
for the paper's plain version.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

from vinenav.bench.timing import measure
from vinenav.core.camera import Intrinsics, frame_intrinsics
from vinenav.core.detector import detect_window
from vinenav.core.settings import DetectorConfig, VinenavConfig
from vinenav.core.stages import STAGES, StageClock
from vinenav.factory import create_planner
from vinenav.synthetic.scenes import RowScene, lane_centre_column, render, vanishing_column

#: The depth path's target (issue 13): frames/s on one core at 640 x 480.
TARGET_FPS = 2000.0
#: Per-stage budgets (median ms) that add up to less than the target's 0.5 ms a frame; the
#: stages of :data:`vinenav.core.stages.STAGES` not named here share ``glue``.
STAGE_BUDGETS_MS: dict[str, float] = {
    "detector": 0.18,
    "obstacle": 0.05,
    "row_end": 0.05,
    "glue": 0.15,
}
#: The stages the ``glue`` budget covers: frame checks, mount estimate, law + lane term,
#: shaping and telemetry.
GLUE_STAGES: tuple[str, ...] = ("frames", "mount", "law_lane", "shaping_telemetry")


def paper_detector(cfg: DetectorConfig) -> DetectorConfig:
    """The paper's plain Algorithm 1: full-resolution mask, no sky cut, no hole test."""
    return dataclasses.replace(
        cfg,
        downsample=1,
        sky_cut=False,
        min_border_ratio=0.0,
        column_profile=0.0,
        core_ratio=0.0,
        washout_invalid_fraction=1.0,
        washout_fragments=False,
        open_above_horizon=False,
        drop_capped=False,
        max_width_fraction=1.0,
    )


def lane_interval(
    scene: RowScene, intr: Intrinsics, near_m: float, margin_px: float
) -> tuple[float, float]:
    """Columns that steer the robot into the lane, widened by ``margin_px``.

    Any point of the lane centre line beyond the near edge of the far field (``near_m``) is a
    correct aim: from the lane centre at ``near_m`` (corrects the offset soonest) to the
    vanishing point (corrects only the heading). The detector sees the lane between those, so
    its window centre must lie between them.
    """
    a = lane_centre_column(scene, intr, near_m)
    b = vanishing_column(scene, intr)
    return min(a, b) - margin_px, max(a, b) + margin_px


def random_scene(rng: np.random.Generator, **overrides: Any) -> RowScene:
    """A scene drawn from the ranges the detector is specified to handle."""
    values: dict[str, Any] = {
        "lateral_offset_m": float(rng.uniform(-0.35, 0.35)),
        "yaw_deg": float(rng.uniform(-20.0, 20.0)),
        "row_end_m": float(rng.uniform(10.0, 60.0)),
        "sky": str(rng.choice(["far", "invalid"])),
        "beyond": str(rng.choice(["far", "invalid"])),
        "holes": int(rng.integers(0, 8)),
        "invalid_fraction": float(rng.uniform(0.0, 0.05)),
        "noise_k": 0.01,
    }
    values.update(overrides)
    return RowScene(**values)


def _near_edge_m(cfg: DetectorConfig, max_depth_mm: int) -> float:
    return cfg.far_ratio * max_depth_mm / 1000.0


def accuracy(
    cfg: DetectorConfig,
    intr: Intrinsics,
    max_depth_mm: int,
    scenes: list[RowScene],
    seed: int = 0,
    progress: bool = False,
) -> dict[str, Any]:
    """Share of ``scenes`` whose window centre lies in the lane interval (overall and by sky),
    and how far outside it the others fell (px beyond the margin)."""
    margin = 8.0  # px: a 4x coarser mask and sensor noise move a region edge by a few pixels
    near_m = 0.8 * _near_edge_m(cfg, max_depth_mm)  # noise lets a little nearer depth in
    found, misses = 0, []
    hits_by_sky: dict[str, list[bool]] = {"far": [], "invalid": []}
    for i, scene in enumerate(tqdm(scenes, desc="accuracy", disable=not progress, leave=False)):
        depth, _ = render(scene, intr, seed + i)
        det = detect_window(depth, cfg, max_depth_mm)
        hit = False
        if det.window is not None:
            found += 1
            lo, hi = lane_interval(scene, intr, near_m, margin)
            col = det.window.center_x
            hit = lo <= col <= hi
            if not hit:
                misses.append(max(lo - col, col - hi))
        hits_by_sky[scene.sky].append(hit)
    hits = sum(sum(v) for v in hits_by_sky.values())
    return {
        "frames": len(scenes),
        "found": found,
        "in_lane": hits,
        "in_lane_fraction": hits / len(scenes) if scenes else math.nan,
        **{
            f"in_lane_fraction_sky_{sky}": sum(v) / len(v) if v else math.nan
            for sky, v in hits_by_sky.items()
        },
        "outside_median_px": float(np.median(misses)) if misses else 0.0,
        "outside_max_px": float(np.max(misses)) if misses else 0.0,
    }


def time_depth_path(
    frames: list[np.ndarray],
    cfg: VinenavConfig,
    repeats: int,
    lane: bool = True,
    stages: bool = False,
) -> dict[str, Any]:
    """Median / p99 milliseconds and frames/s of the :class:`Planner` itself in depth mode
    (frame check, obstacle check, detector, control law, lane centring unless ``lane`` is
    False, command shaping) per frame, and the median thread CPU time; with ``stages``, a
    second pass of as many frames gives the per-stage times (:func:`stage_times`)."""
    if not lane:
        cfg = dataclasses.replace(cfg, lane=dataclasses.replace(cfg.lane, gain_rad_s_per_m=0.0))
    cfg = dataclasses.replace(cfg, planner=dataclasses.replace(cfg.planner, mode="depth"))
    planner = create_planner(cfg)
    frame = itertools.cycle(frames).__next__
    timing = measure(lambda: planner.step(frame()), repeats)
    # The thread's CPU time beside the wall time: on a busy machine the wall time also holds
    # the time other processes had the core.
    out: dict[str, Any] = {
        "median_ms": timing.median_ms,
        "p99_ms": timing.p99_ms,
        "fps": timing.fps,
        "cpu_median_ms": timing.cpu_median_ms,
    }
    if stages:
        # Its own pass: the clock's marks (~0.1 us each) stay out of the total above.
        planner.reset()
        planner.stage_clock = StageClock()
        for _ in range(repeats):
            planner.step(frame())
        out["stages"] = stage_times(planner.stage_clock)
    return out


def stage_times(clock: StageClock) -> dict[str, Any]:
    """Each stage's median and mean ms over the clock's frames, the ``glue`` stages' sum
    (:data:`GLUE_STAGES`) and whether each budget of :data:`STAGE_BUDGETS_MS` is met by the
    medians."""
    if not clock.frames:
        raise ValueError("no frames timed")
    per = {s: np.array([f[s] for f in clock.frames]) * 1e3 for s in STAGES}
    glue = np.sum([per[s] for s in GLUE_STAGES], axis=0)
    median = {s: float(np.median(v)) for s, v in per.items()}
    median["glue"] = float(np.median(glue))
    return {
        "frames": len(clock.frames),
        "median_ms": median,
        "mean_ms": {s: float(v.mean()) for s, v in per.items()} | {"glue": float(glue.mean())},
        "budget_ms": dict(STAGE_BUDGETS_MS),
        "within_budget": {s: median[s] <= b for s, b in STAGE_BUDGETS_MS.items()},
        "glue_stages": list(GLUE_STAGES),
    }


def time_plain_opencv(frames: list[np.ndarray], repeats: int) -> dict[str, float]:
    """Reference: a bare OpenCV threshold + external contours + bounding boxes per frame, to
    compare this machine with the paper's ~0.25 ms."""
    frame = itertools.cycle(frames).__next__

    def threshold_contours() -> None:
        mask = (frame() > 4000).view(np.uint8)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        if contours:
            max((cv2.boundingRect(c) for c in contours), key=lambda r: r[2] * r[3])

    timing = measure(threshold_contours, repeats)
    return {"median_ms": timing.median_ms, "p99_ms": timing.p99_ms}


def bench_depth(
    repeats: int = 5000, accuracy_frames: int = 200, quick: bool = False
) -> dict[str, Any]:
    """The ``vinenav bench`` "depth" section (one thread)."""
    if quick:
        repeats, accuracy_frames = min(repeats, 300), min(accuracy_frames, 6)
    cv2.setNumThreads(1)
    cfg = VinenavConfig()
    intr = cfg.camera.depth
    rng = np.random.default_rng(2)
    # Rendered with the intrinsics the planner reads its depth frame with (colour's: aligned).
    seen = frame_intrinsics(cfg.camera)
    frames = [render(random_scene(rng), seen, i)[0] for i in range(20)]
    result: dict[str, Any] = {
        "frame": f"{intr.width}x{intr.height} uint16 synthetic rows, noise 0.01 z^2, 0-5 % invalid",
        "threads": 1,
        "downsample": cfg.detector.downsample,
        **time_depth_path(frames, cfg, repeats, stages=True),
        "target_fps": TARGET_FPS,
        "without_lane_centring": time_depth_path(frames, cfg, repeats, lane=False),
        "opencv_threshold_contours": time_plain_opencv(frames, max(200, repeats // 5)),
    }
    result["meets_target"] = result["fps"] >= TARGET_FPS
    scenes = [random_scene(rng) for _ in range(accuracy_frames)]
    max_mm = cfg.camera.max_depth_mm
    result["accuracy"] = accuracy(cfg.detector, intr, max_mm, scenes, 100, progress=True)
    result["accuracy_paper_plain"] = accuracy(
        paper_detector(cfg.detector), intr, max_mm, scenes, 100, progress=True
    )
    # Harder than specified: bare trunks up to 0.2 m let the next lane show through.
    trunks = ((-1, 0.0, 60.0, 0.0, 0.2), (1, 0.0, 60.0, 0.0, 0.2))
    scenes = [random_scene(rng, hole_boxes=trunks) for _ in range(max(1, accuracy_frames // 4))]
    result["accuracy_trunks_0.2m"] = accuracy(cfg.detector, intr, max_mm, scenes, 500)
    result["accuracy_trunks_0.2m_paper_plain"] = accuracy(
        paper_detector(cfg.detector), intr, max_mm, scenes, 500
    )
    return result
