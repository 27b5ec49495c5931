"""Optional command shaping: exponential smoothing and acceleration limits.

Off by default (alpha = 1, no limits), which is the paper's controller. Stops are never
shaped: the planner passes them through and the shaper restarts from zero velocity.
"""

from __future__ import annotations

from vinenav.core.settings import ControlConfig


class CommandShaper:
    """Stateful filter over (linear, angular); ``dt`` comes from the frame stamps."""

    def __init__(self, cfg: ControlConfig) -> None:
        self.cfg = cfg
        # Once: the config is frozen, and the planner asks on every frame.
        self._active = (
            cfg.smoothing_alpha < 1.0
            or cfg.max_linear_accel_m_s2 > 0
            or cfg.max_angular_accel_rad_s2 > 0
        )
        self.reset()

    @property
    def active(self) -> bool:
        return self._active

    def reset(self) -> None:
        self._last: tuple[float, float] | None = None
        self._stamp: float | None = None

    def stopped(self, stamp_s: float | None) -> None:
        """The robot was commanded to stop: the next command ramps up from zero. ``stamp_s``
        None (the stop's stamp was unreadable) keeps the previous stamp."""
        self._last = (0.0, 0.0)
        if stamp_s is not None:
            self._stamp = stamp_s

    def went_out(self, linear: float, angular: float, stamp_s: float) -> None:
        """A command shaped elsewhere went out: the next one is limited relative to it."""
        self._last, self._stamp = (linear, angular), stamp_s

    def __call__(self, linear: float, angular: float, stamp_s: float) -> tuple[float, float]:
        if not self._active:
            return linear, angular
        last, prev_stamp = self._last, self._stamp
        self._stamp = stamp_s
        if last is None:
            self._last = (linear, angular)
            return linear, angular
        a = self.cfg.smoothing_alpha
        lin = a * linear + (1.0 - a) * last[0]
        ang = a * angular + (1.0 - a) * last[1]
        dt = max(0.0, stamp_s - prev_stamp) if prev_stamp is not None else 0.0
        lin = _limit(
            lin, last[0], self.cfg.max_linear_accel_m_s2 * dt, self.cfg.max_linear_accel_m_s2
        )
        ang = _limit(
            ang, last[1], self.cfg.max_angular_accel_rad_s2 * dt, self.cfg.max_angular_accel_rad_s2
        )
        self._last = (lin, ang)
        return lin, ang


def _limit(value: float, last: float, step: float, accel: float) -> float:
    if accel <= 0:
        return value
    return min(max(value, last - step), last + step)
