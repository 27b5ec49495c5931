"""The camera mount from a TF transform (vinenav.ros.mount), by hand-built quaternions."""

from __future__ import annotations

import math

import pytest

from vinenav.errors import ConfigError
from vinenav.ros.mount import mount_from_transform, rotation

#: a level, forward-looking optical frame in the body frame (x forward, y left, z up):
#: optical x (right) = -y, optical y (down) = -z, optical z (forward) = +x
OPTICAL = (-0.5, 0.5, -0.5, 0.5)


def _mul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    """The Hamilton product a * b of (x, y, z, w) quaternions: b first, then a."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _about(axis: int, deg: float) -> tuple[float, ...]:
    q = [0.0, 0.0, 0.0, math.cos(math.radians(deg) / 2)]
    q[axis] = math.sin(math.radians(deg) / 2)
    return tuple(q)


def test_the_optical_convention() -> None:
    r = rotation(OPTICAL)
    assert r[:, 0] == pytest.approx([0, -1, 0], abs=1e-12)  # image right = robot right
    assert r[:, 1] == pytest.approx([0, 0, -1], abs=1e-12)  # image down = down
    assert r[:, 2] == pytest.approx([1, 0, 0], abs=1e-12)  # optical axis = forward


def test_a_level_camera() -> None:
    m = mount_from_transform((0.2, -0.03, 0.45), OPTICAL)
    assert (m.height_m, m.forward_m, m.lateral_m) == (0.45, 0.2, -0.03)
    assert (m.pitch_deg, m.roll_deg) == pytest.approx((0.0, 0.0), abs=1e-9)


# a grid, not hypothesis: this file is collected by the ROS 1 suite too (.venv-ros1 has none)
@pytest.mark.parametrize("pitch_deg", [-40.0, -12.5, 0.0, 3.0, 40.0])
@pytest.mark.parametrize("roll_deg", [-40.0, -7.0, 0.0, 0.5, 40.0])
def test_pitch_and_roll_come_back(pitch_deg: float, roll_deg: float) -> None:
    """Rolled about the forward axis (+: the left side up, the right side down), then pitched
    about the left axis (REP 103: + turns the nose down, so pitch up is a negative turn)."""
    q = _mul(_about(1, -pitch_deg), _mul(_about(0, roll_deg), OPTICAL))
    m = mount_from_transform((0.0, 0.0, 0.5), q)
    assert m.pitch_deg == pytest.approx(pitch_deg, abs=1e-6)
    assert m.roll_deg == pytest.approx(roll_deg, abs=1e-6)


def test_no_mount() -> None:
    with pytest.raises(ValueError, match=r"quaternion \(0, 0, 0, 0\) has no length"):
        mount_from_transform((0.0, 0.0, 0.5), (0, 0, 0, 0))
    with pytest.raises(ConfigError, match=r"camera.mount.height_m: 0.0 must be greater than 0.05"):
        mount_from_transform((0.0, 0.0, 0.0), OPTICAL)  # on the ground: below 0.05 m


@pytest.mark.parametrize("yaw_deg", [0.0, 30.0, 90.0, -135.0, 180.0])
def test_the_heading_of_an_odometry_pose(yaw_deg: float) -> None:
    from vinenav.ros.mount import yaw_of

    half = math.radians(yaw_deg) / 2
    got = yaw_of((0.0, 0.0, math.sin(half), math.cos(half)))
    # +-180 degrees are one heading
    assert math.cos(got - math.radians(yaw_deg)) == pytest.approx(1.0)
    assert math.sin(got - math.radians(yaw_deg)) == pytest.approx(0.0, abs=1e-12)
