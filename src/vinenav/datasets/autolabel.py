"""The auto-labeller: while the depth layer is confident, its d labels the RGB frame.

The paper's closing idea: a window found at ``d`` px right of the image centre means the
camera points at the left side of the row, so the frame is a ``left`` example (d < 0:
``right``; |d| small: ``center``). Between "small" (``center_fraction`` of the width) and
"clearly off-centre" (``side_fraction``) lies a dead band where no label is given: the row
end's image position also moves with the robot's lateral offset and the row's curvature, so
frames near the class boundary are the likeliest to be wrong. A frame is kept only when

* the command came from the depth layer (a window was found), for ``stable_frames`` frames
  in a row, with d moving less than ``max_jitter_fraction`` of the width over them (one odd
  detection - a gap in the canopy - is not trusted);
* the same class was not labelled less than ``min_interval_s`` ago (near-duplicates teach
  nothing; per class, so the rarer side classes are not crowded out by ``center``);
* the frame is sharp: variance of the Laplacian at least ``min_sharpness`` (the paper picked
  the least blurred of every six frames the same way).

numpy/OpenCV only, so it runs on the robot next to the planner.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from vinenav.config import spec
from vinenav.core.types import Command, Source
from vinenav.datasets.sharpness import sharpness
from vinenav.errors import ConfigError


@dataclass(frozen=True)
class AutoLabelConfig:
    """When a frame is labelled, and how."""

    center_fraction: float = spec(
        0.06,
        "|d| below this fraction of the width is 'center' (~3.5 deg on a D435i)",
        gt=0.0,
        lt=0.5,
    )
    side_fraction: float = spec(
        0.2, "|d| above this fraction of the width is 'left'/'right' (~12 deg)", gt=0.0, le=0.5
    )
    stable_frames: int = spec(3, "consecutive depth-layer frames needed before labelling", ge=1)
    max_jitter_fraction: float = spec(
        0.05, "largest spread of d over those frames, as a fraction of the width", gt=0.0, le=1.0
    )
    min_interval_s: float = spec(0.5, "at most one label per class in this time", ge=0.0)
    min_sharpness: float = spec(
        20.0,
        "minimum variance of the Laplacian of the grey frame, in vinenav.datasets.sharpness's "
        "scale (0-255 grey, interior pixels; 0: keep all)",
        ge=0.0,
    )

    def __post_init__(self) -> None:
        if self.side_fraction < self.center_fraction:
            raise ConfigError(
                f"{self.side_fraction} is below center_fraction ({self.center_fraction})",
                key="side_fraction",
            )


# Decision reasons: stable strings for logs, reports and tests.
LABELLED = "labelled"
NOT_DEPTH = "depth layer not in control"
UNSTABLE = "depth layer not yet stable"
JITTER = "d not stable"
RATE = "rate limited"
BLURRED = "too blurred"
BETWEEN = "d between classes"


def label_from_d(
    d_px: float, width_px: int, center_fraction: float, side_fraction: float | None = None
) -> str | None:
    """The class a window offset implies: d > 0 (row end right of centre) -> ``left``;
    None in the dead band between ``center_fraction`` and ``side_fraction`` of the width."""
    if width_px <= 0:
        raise ValueError(f"frame width must be positive, got {width_px}")
    if not math.isfinite(d_px):
        raise ValueError(f"d must be a finite number of pixels, got {d_px}")
    if abs(d_px) < center_fraction * width_px:
        return "center"
    side = center_fraction if side_fraction is None else side_fraction
    if abs(d_px) < side * width_px:
        return None
    return "left" if d_px > 0 else "right"


def truth_label(yaw_deg: float, boundary_deg: float) -> str:
    """The class a camera yaw relative to the row implies (REP 103: yaw > 0 is turned left,
    towards the left side of the row)."""
    if abs(yaw_deg) < boundary_deg:
        return "center"
    return "left" if yaw_deg > 0 else "right"


@dataclass(frozen=True)
class Decision:
    """Whether a frame was labelled, as what, and why (not)."""

    label: str | None
    reason: str
    d_px: float | None = None
    sharpness: float | None = None


class AutoLabeler:
    """Feed it every frame with the planner's command; it says which frames to keep."""

    def __init__(self, config: AutoLabelConfig | None = None) -> None:
        self.config = config or AutoLabelConfig()
        self._recent: deque[float] = deque(maxlen=self.config.stable_frames)
        self._last: dict[str, float] = {}

    def reset(self) -> None:
        """Forget the recent history (a new episode, a pause)."""
        self._recent.clear()
        self._last.clear()

    def offer(self, rgb: np.ndarray, command: Command, time_s: float) -> Decision:
        cfg = self.config
        if command.source is not Source.DEPTH or command.d_px is None:
            self._recent.clear()
            return Decision(None, NOT_DEPTH)
        d = float(command.d_px)
        width = int(rgb.shape[1])
        self._recent.append(d)
        if len(self._recent) < cfg.stable_frames:
            return Decision(None, UNSTABLE, d)
        if max(self._recent) - min(self._recent) > cfg.max_jitter_fraction * width:
            return Decision(None, JITTER, d)
        label = label_from_d(d, width, cfg.center_fraction, cfg.side_fraction)
        if label is None:
            return Decision(None, BETWEEN, d)
        last = self._last.get(label)
        if last is not None and time_s - last < cfg.min_interval_s:
            return Decision(None, RATE, d)
        sharp = sharpness(rgb)
        if sharp < cfg.min_sharpness:
            return Decision(None, BLURRED, d, sharp)
        self._last[label] = time_s
        return Decision(label, LABELLED, d, sharp)
