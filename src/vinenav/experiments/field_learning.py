"""Field learning in the simulator: the robot drives a vineyard with its depth layer and
labels its own camera frames, each checked against the simulator's ground truth.

To give the CNN all three classes the camera must sometimes look away from the row end, so
the drive has deliberate heading perturbations: every few seconds the command is replaced by
a short turn to a random side (ended early once the row end nears the image edge, using only
what the robot sees), and the depth layer then steers back (labelling the frames on
the way as ``left``/``right``, and ``center`` once it is straight again). The truth of a frame
is the class of the camera's yaw relative to the row under the data set's own definition:
``center`` within the simulator data set's centre half-width (7 deg,
:class:`vinenav.sim.synth.YawRanges`), ``left``/``right`` beyond it.

The manifest holds only what the robot itself knows: the label and ``yaw_deg`` from the depth
layer's ``d_px`` (``atan(d / fx)``, as ``autolabel --recording`` writes it), so a heading model
fine-tunes on the robot's estimate, not on the simulator's truth. The truth goes to
``DIR/truth.csv`` (path, true yaw) beside it, for judging and for the control run
(:func:`vinenav.experiments.field_report.oracle_copy`).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from vinenav.config import from_mapping, spec
from vinenav.core.camera import scaled
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import LABELS, Command, Source
from vinenav.datasets.autolabel import AutoLabelConfig, AutoLabeler, truth_label
from vinenav.datasets.from_recording import yaw_from_d
from vinenav.datasets.writer import AutoLabelWriter, split_for_finetuning
from vinenav.errors import DatasetError
from vinenav.factory import create_planner
from vinenav.io.drive import drive
from vinenav.io.sources import Frame

PERTURBATION = "heading perturbation"
#: Beside the manifest: each auto-labelled frame's true yaw (the simulator's), never trained on.
TRUTH = "truth.csv"


@dataclass(frozen=True)
class PerturbConfig:
    """Deliberate turns away from the row end, so side views occur."""

    every_s: tuple[float, float] = spec((1.5, 3.5), "gap between perturbations, drawn uniformly")
    duration_s: tuple[float, float] = spec(
        (0.3, 0.9), "length of one perturbation, drawn uniformly"
    )
    rate_rad_s: float = spec(0.6, "turn rate during a perturbation", gt=0.0, le=2.0)
    linear_m_s: float = spec(0.2, "forward speed during a perturbation", ge=0.0, le=1.0)
    max_stops: int = spec(5, "consecutive stops (window lost) before a new episode", ge=1)
    max_d_fraction: float = spec(
        0.35,
        "a turn ends once the row end is this far off-centre (fraction of the width)",
        gt=0.0,
        le=0.5,
    )


@dataclass
class CollectReport:
    domain: str
    steps: int = 0
    episodes: int = 0
    labels: Counter[str] = field(default_factory=Counter)
    wrong: Counter[str] = field(default_factory=Counter)
    reasons: Counter[str] = field(default_factory=Counter)
    outcomes: Counter[str] = field(default_factory=Counter)
    boundary_deg: float = 0.0
    yaw_abs_deg: list[float] = field(default_factory=list)

    @property
    def labelled(self) -> int:
        return sum(self.labels.values())

    def as_dict(self) -> dict[str, Any]:
        n = self.labelled
        return {
            "domain": self.domain,
            "steps": self.steps,
            "episodes": self.episodes,
            "labelled": n,
            "labels": {k: self.labels.get(k, 0) for k in LABELS},
            "wrong": {k: self.wrong.get(k, 0) for k in LABELS},
            "wrong_share": sum(self.wrong.values()) / n if n else None,
            "wrong_share_by_label": {
                k: self.wrong[k] / self.labels[k] for k in LABELS if self.labels.get(k)
            },
            "truth_boundary_deg": self.boundary_deg,
            "median_abs_yaw_deg": float(np.median(self.yaw_abs_deg)) if self.yaw_abs_deg else None,
            "decisions": dict(self.reasons),
            "episode_outcomes": dict(self.outcomes),
        }


class _Steering:
    """One episode's heading perturbations: the command the robot is sent instead of the
    planner's while a turn lasts (see the module docstring)."""

    def __init__(self, pcfg: PerturbConfig, rng: np.random.Generator) -> None:
        self.pcfg = pcfg
        self.rng = rng
        self.next_turn = float(rng.uniform(*pcfg.every_s))
        self.turn_until, self.turn_sign = -1.0, 1.0
        self.stops = 0  # consecutive stops: the window is lost

    @property
    def lost(self) -> bool:
        """Stopped too many frames in a row: the episode ends, a new one begins."""
        return self.stops >= self.pcfg.max_stops

    def __call__(self, frame: Frame, cmd: Command) -> Command:
        pcfg, t = self.pcfg, frame.stamp_s
        if t >= self.next_turn:
            self.turn_until = t + float(self.rng.uniform(*pcfg.duration_s))
            self.turn_sign = float(self.rng.choice((-1.0, 1.0)))
            self.next_turn = self.turn_until + float(self.rng.uniform(*pcfg.every_s))
        # A turn ends early once the row end nears the image edge or is lost: beyond the
        # field of view the depth layer only finds gaps in the canopy, and labels go wrong.
        assert frame.rgb is not None
        width = frame.rgb.shape[1]
        if t < self.turn_until and (
            cmd.d_px is None or abs(cmd.d_px) > pcfg.max_d_fraction * width
        ):
            self.turn_until = t
        self.stops = self.stops + 1 if cmd.is_stop else 0
        if t < self.turn_until:
            return Command(
                pcfg.linear_m_s, self.turn_sign * pcfg.rate_rad_s, Source.STOP, PERTURBATION
            )
        return cmd


def append_truth(root: str | Path, path: str, yaw_deg: float) -> None:
    """Add one frame's true yaw to ``root/truth.csv`` (created with its header)."""
    file = Path(root) / TRUTH
    new = not file.exists()
    with file.open("a", encoding="utf-8") as fh:
        if new:
            fh.write("path,yaw_deg\n")
        fh.write(f"{path},{yaw_deg:.3f}\n")


def read_truth(root: str | Path) -> dict[str, float]:
    """``root/truth.csv`` as {manifest path: true yaw (deg)}; {} if there is none."""
    file = Path(root) / TRUTH
    if not file.exists():
        return {}
    out: dict[str, float] = {}
    lines = file.read_text(encoding="utf-8").splitlines()
    if not lines or lines[0] != "path,yaw_deg":
        raise DatasetError(f"{file}: header must be 'path,yaw_deg'")
    for lineno, line in enumerate(lines[1:], start=2):
        path, sep, yaw = line.rpartition(",")
        try:
            if not sep or not path:
                raise ValueError("expected 'path,yaw_deg'")
            out[path] = float(yaw)
        except ValueError as exc:
            raise DatasetError(f"{file}:{lineno}: {exc}") from exc
    return out


def collect(
    out_dir: str | Path,
    vineyard: str,
    n_labels: int,
    seed: int = 0,
    image_scale: float = 0.5,
    planner_config: VinenavConfig | None = None,
    label_config: AutoLabelConfig | None = None,
    perturb: PerturbConfig | None = None,
    max_steps: int | None = None,
    progress: bool = True,
    truth_boundary_deg: float | None = None,
) -> CollectReport:
    """Drive ``vineyard`` until ``n_labels`` frames are auto-labelled into ``out_dir``: one
    :func:`vinenav.io.drive.drive` per episode of the default simulator."""
    from vinenav.sim.config import SimConfig
    from vinenav.sim.source import SimSource
    from vinenav.sim.synth import YawRanges
    from vinenav.sim.wrappers import make_env

    if truth_boundary_deg is None:
        truth_boundary_deg = float(YawRanges().center[1])

    if n_labels <= 0:
        raise ValueError(f"number of labels {n_labels} must be positive")
    cfg = planner_config or VinenavConfig()
    # Only the depth layer labels, so only it drives: a CNN could not be judged here.
    cfg = replace(cfg, planner=replace(cfg.planner, mode="depth"))
    lcfg = label_config or AutoLabelConfig()
    pcfg = perturb or PerturbConfig()
    sim_cfg = from_mapping(
        SimConfig, {"vineyard": vineyard, "image_scale": image_scale, "row_length_m": 0.0}, "sim"
    )
    limit = max_steps if max_steps is not None else 40 * n_labels
    rng = np.random.default_rng(seed)
    env = make_env(sim_cfg)
    planner = create_planner(cfg)
    labeler = AutoLabeler(lcfg)
    writer = AutoLabelWriter(out_dir, domain=vineyard)
    report = CollectReport(domain=vineyard, boundary_deg=truth_boundary_deg, episodes=1)
    bar = tqdm(total=n_labels, desc=f"autolabel {vineyard}", unit="label", disable=not progress)

    def label(frame: Frame, cmd: Command) -> None:
        assert frame.rgb is not None
        report.steps += 1  # every frame is a step: its command is always carried out
        decision = labeler.offer(frame.rgb, cmd, frame.stamp_s)
        report.reasons[decision.reason] += 1
        if decision.label is None or decision.d_px is None:
            return
        yaw = math.degrees(float(frame.info["heading_error_rad"]))  # type: ignore[arg-type]
        truth = truth_label(yaw, report.boundary_deg)
        # What the robot knows: the heading its depth layer implies (not the truth).
        # d is in the depth frame's pixels: the lens scaled to that frame's size (the
        # simulator renders at image_scale, the configured camera is full size).
        assert frame.depth is not None
        height, width = frame.depth.shape[:2]
        fx = scaled(planner.intrinsics_for(frame.intrinsics), width, height).fx
        seen = yaw_from_d(decision.d_px, fx)
        sample = writer.add(
            frame.rgb,
            decision.label,
            frame.stamp_s,
            decision.d_px,
            round(seen, 3),
            truth == decision.label,
        )
        append_truth(out_dir, sample.path, yaw)
        report.labels[decision.label] += 1
        report.yaw_abs_deg.append(abs(yaw))
        if truth != decision.label:
            report.wrong[decision.label] += 1
        bar.update()

    def finished() -> bool:
        return report.labelled >= n_labels or report.steps >= limit

    try:
        while not finished():
            if report.steps:  # a new episode: the labeller's history is of another row
                labeler.reset()
            steering = _Steering(pcfg, rng)

            def episode_over(steering: _Steering = steering) -> bool:
                return finished() or steering.lost

            source = SimSource(env, seed=seed if report.steps == 0 else None)
            drive(source, planner, label, override=steering, until=episode_over)
            if source.outcome or steering.lost:
                report.outcomes[source.outcome or "window lost"] += 1
                report.episodes += 1
    finally:
        bar.close()
        env.close()
    if report.labelled:
        split_for_finetuning(out_dir, seed)
    return report
