"""Exponential smoothing and acceleration limits (off by default)."""

from __future__ import annotations

import pytest

from vinenav.core.settings import ControlConfig
from vinenav.core.shaping import CommandShaper


def test_off_by_default_passes_through() -> None:
    shaper = CommandShaper(ControlConfig())
    assert not shaper.active
    assert shaper(0.7, -0.3, 0.0) == (0.7, -0.3)
    assert shaper(0.1, 0.9, 0.01) == (0.1, 0.9)


def test_exponential_filter() -> None:
    shaper = CommandShaper(ControlConfig(smoothing_alpha=0.25))
    assert shaper(1.0, 0.0, 0.0) == (1.0, 0.0)  # the first command is taken as it is
    # 0.25 * 0 + 0.75 * 1 = 0.75; 0.25 * 1 + 0.75 * 0 = 0.25
    assert shaper(0.0, 1.0, 0.1) == pytest.approx((0.75, 0.25))


def test_acceleration_limits_use_the_stamps() -> None:
    shaper = CommandShaper(ControlConfig(max_linear_accel_m_s2=1.0, max_angular_accel_rad_s2=2.0))
    shaper.stopped(5.0)
    assert shaper(1.0, -1.0, 5.1) == pytest.approx((0.1, -0.2))  # 1 m/s^2 and 2 rad/s^2 * 0.1 s
    assert shaper(1.0, -1.0, 5.3) == pytest.approx((0.3, -0.6))
    assert shaper(0.0, 0.0, 5.4) == pytest.approx((0.2, -0.4))  # decelerates at the limit too


def test_stamps_going_backwards_do_not_accelerate() -> None:
    shaper = CommandShaper(ControlConfig(max_linear_accel_m_s2=1.0))
    shaper.stopped(10.0)
    assert shaper(1.0, 0.0, 9.0) == (0.0, 0.0)
