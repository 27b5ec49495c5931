"""Equations (2) and (3) of the paper, and the discrete ML controller."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vinenav.core.control import class_command, control_law
from vinenav.core.settings import CnnControlConfig, ControlConfig

PAPER = ControlConfig()  # 1 m/s, 1 rad/s, as in the paper's Figure 4


@pytest.mark.parametrize(
    ("d", "linear", "angular"),
    [
        (0.0, 1.0, 0.0),
        (160.0, 0.75, -0.25),  # d = w/4: (160/320)^2 = 1/4
        (-160.0, 0.75, 0.25),
        (320.0, 0.0, -1.0),  # d = w/2
        (-320.0, 0.0, 1.0),
        (80.0, 0.9375, -0.0625),  # (80/320)^2 = 1/16
        (500.0, 0.0, -1.0),  # clamped to w/2
        (-10_000.0, 0.0, 1.0),
    ],
)
def test_paper_values_at_640(d: float, linear: float, angular: float) -> None:
    assert control_law(d, 640, PAPER) == pytest.approx((linear, angular))


def test_scales_with_the_configured_maxima() -> None:
    cfg = ControlConfig(max_linear_m_s=0.5, max_angular_rad_s=2.0)
    # w = 320, d = 80 = w/4: ratio 1/4 -> 0.5 * 3/4 and -2 * 1/4
    assert control_law(80.0, 320, cfg) == pytest.approx((0.375, -0.5))


def test_right_of_centre_turns_right_rep103() -> None:
    _, angular = control_law(40.0, 640, PAPER)
    assert angular < 0  # angular.z < 0 is a right turn


@pytest.mark.parametrize(
    ("d", "width", "message"),
    [
        (0.0, 0, "frame width must be positive, got 0"),
        (float("nan"), 640, "d must be a finite number of pixels, got nan"),
        (float("inf"), 640, "d must be a finite number of pixels, got inf"),
    ],
)
def test_bad_arguments(d: float, width: int, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        control_law(d, width, PAPER)


widths = st.integers(min_value=2, max_value=4096)
maxima = st.floats(min_value=0.0, max_value=2.0)


@given(d=st.floats(-5000, 5000), width=widths, vmax=maxima, wmax=maxima)
def test_bounds(d: float, width: int, vmax: float, wmax: float) -> None:
    cfg = ControlConfig(max_linear_m_s=vmax, max_angular_rad_s=wmax)
    linear, angular = control_law(d, width, cfg)
    assert 0.0 <= linear <= vmax
    assert abs(angular) <= wmax


@given(d=st.floats(-5000, 5000), width=widths)
def test_mirror_negates_angular_keeps_linear(d: float, width: int) -> None:
    linear, angular = control_law(d, width, PAPER)
    linear_m, angular_m = control_law(-d, width, PAPER)
    assert linear_m == linear
    assert angular_m == -angular


@given(a=st.floats(0, 5000), b=st.floats(0, 5000), width=widths, sign=st.sampled_from([1, -1]))
def test_turning_grows_and_speed_drops_with_distance(
    a: float, b: float, width: int, sign: int
) -> None:
    near, far = sorted((a, b))
    lin_near, ang_near = control_law(sign * near, width, PAPER)
    lin_far, ang_far = control_law(sign * far, width, PAPER)
    assert abs(ang_far) >= abs(ang_near)
    assert lin_far <= lin_near


def test_class_commands_follow_the_labels() -> None:
    cfg = CnnControlConfig()
    assert class_command("left", cfg) == (0.3, -0.5)  # camera at the left side: turn right
    assert class_command("center", cfg) == (0.5, 0.0)
    assert class_command("right", cfg) == (0.3, 0.5)
    custom = CnnControlConfig(center=(0.8, 0.1))
    assert class_command("center", custom) == (0.8, 0.1)


def test_unknown_class_is_refused() -> None:
    with pytest.raises(
        ValueError, match=r"unknown class 'up' \(expected one of left, center, right\)"
    ):
        class_command("up", CnnControlConfig())
