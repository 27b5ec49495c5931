"""The paper's parabolic control law, equations (2) and (3).

    angular = -sign(d) * max_angular * d^2 / (w/2)^2
    linear  =  max_linear * (1 - d^2 / (w/2)^2)

with d clamped to +-w/2. ROS REP 103: angular > 0 turns left, so a row end right of the
image centre (d > 0) gives angular < 0 and the robot turns right, towards it.
"""

from __future__ import annotations

import math

from vinenav.core.settings import CnnControlConfig, ControlConfig
from vinenav.core.types import LABELS


def control_law(d_px: float, width_px: int, cfg: ControlConfig) -> tuple[float, float]:
    """(linear m/s, angular rad/s) for a window ``d_px`` right of the centre of the frame."""
    if width_px <= 0:
        raise ValueError(f"frame width must be positive, got {width_px}")
    if not math.isfinite(d_px):
        raise ValueError(f"d must be a finite number of pixels, got {d_px}")
    half = width_px / 2.0
    d = min(max(d_px, -half), half)
    ratio = (d / half) ** 2
    angular = -math.copysign(cfg.max_angular_rad_s * ratio, d) if d != 0 else 0.0
    linear = cfg.max_linear_m_s * (1.0 - ratio)
    return linear, angular


def class_command(label: str, cfg: CnnControlConfig) -> tuple[float, float]:
    """The discrete ML controller: a class of :data:`LABELS` to (linear, angular)."""
    if label not in LABELS:
        raise ValueError(f"unknown class {label!r} (expected one of {', '.join(LABELS)})")
    linear, angular = getattr(cfg, label)
    return float(linear), float(angular)
