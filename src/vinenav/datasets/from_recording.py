"""Learning from the field, for real: label a robot's own recording from its depth layer.

A recording (rosbag2, ROS 1 bag or RealSense ``.bag``, opened by
:func:`vinenav.io.opening.open_source`) is replayed through the depth-only planner
(:func:`vinenav.io.drive.drive`, the one drive loop); every frame the
:class:`~vinenav.datasets.autolabel.AutoLabeler` trusts (depth layer in control and stable,
d clearly in a class, the frame sharp) is written with its class from d and its heading from
d: the row end ``d`` px right of the principal point is a camera turned
``atan(d / fx)`` to the left (``yaw_deg``, REP 103), with the frame's own intrinsics. Frames
where the depth is unsure are skipped, each with its reason counted.

The result is a data set in the usual layout with train/val splits, ready for
``vinenav train --finetune``.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from vinenav.core.camera import scaled
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import Command
from vinenav.datasets.autolabel import AutoLabelConfig, AutoLabeler
from vinenav.datasets.writer import AutoLabelWriter, split_for_finetuning
from vinenav.io.sources import Frame


@dataclass
class RecordingReport:
    """What a recording gave: frames seen, labels per class, why the others were skipped."""

    recording: str
    domain: str
    frames: int = 0
    labels: Counter[str] = field(default_factory=Counter)
    reasons: Counter[str] = field(default_factory=Counter)

    @property
    def labelled(self) -> int:
        return sum(self.labels.values())

    def as_dict(self) -> dict[str, Any]:
        return {
            "recording": self.recording,
            "domain": self.domain,
            "frames": self.frames,
            "labelled": self.labelled,
            "labels": dict(sorted(self.labels.items())),
            "reasons": dict(sorted(self.reasons.items())),
        }


def yaw_from_d(d_px: float, fx: float) -> float:
    """The camera's yaw relative to the row implied by the row end ``d_px`` right of the
    principal point (> 0: turned left, REP 103), in degrees."""
    return math.degrees(math.atan2(d_px, fx))


def label_recording(
    recording: str | Path,
    out_dir: str | Path,
    planner_config: VinenavConfig | None = None,
    label_config: AutoLabelConfig | None = None,
    domain: str = "",
    max_frames: int | None = None,
    seed: int = 0,
) -> RecordingReport:
    """Label ``recording``'s frames into the data set ``out_dir`` (created or added to)."""
    from vinenav.factory import create_planner
    from vinenav.io.drive import drive
    from vinenav.io.opening import open_source

    cfg = planner_config or VinenavConfig()
    # Only the depth layer labels, so only it plans: the CNN being taught cannot judge.
    cfg = replace(cfg, planner=replace(cfg.planner, mode="depth", model="none"))
    planner = create_planner(cfg)
    labeler = AutoLabeler(label_config)
    name = domain or Path(recording).stem
    writer = AutoLabelWriter(out_dir, domain=name)
    report = RecordingReport(str(recording), name)

    def label(frame: Frame, cmd: Command) -> None:
        report.frames += 1
        if not frame.ok or frame.rgb is None:
            report.reasons[f"no frame pair: {frame.error or 'missing image'}"] += 1
            return
        decision = labeler.offer(frame.rgb, cmd, frame.stamp_s)
        report.reasons[decision.reason] += 1
        if decision.label is None or decision.d_px is None:
            return
        # The lens scaled to the frame d was measured in (a stream at another size than
        # the camera_info or the configured camera).
        assert frame.depth is not None
        height, width = frame.depth.shape[:2]
        fx = scaled(planner.intrinsics_for(frame.intrinsics), width, height).fx
        yaw = yaw_from_d(decision.d_px, fx)
        writer.add(frame.rgb, decision.label, frame.stamp_s, decision.d_px, round(yaw, 3))
        report.labels[decision.label] += 1

    source = open_source(["bag", str(recording)])
    try:
        drive(source, planner, label, max_frames=max_frames)
    finally:
        close = getattr(source, "close", None)
        if close is not None:
            close()
    if report.labelled:
        split_for_finetuning(out_dir, seed)
    return report
