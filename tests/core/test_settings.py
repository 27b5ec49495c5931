"""Bounds on the planner's settings: no configuration can command more than the control limits
or switch the obstacle stop off by a mistake (reliability review findings 2 and 3)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from vinenav.config import ConfigError, parse
from vinenav.core.camera import CameraConfig, Intrinsics
from vinenav.core.settings import CnnControlConfig, VinenavConfig, load_config


def planner(tree: dict[str, object]) -> VinenavConfig:
    cfg: VinenavConfig = parse(tree, ["planner"])["planner"]
    return cfg


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        # finding 2: 100 m/s, reverse, 50 rad/s were all accepted and commanded
        (
            "center",
            [100, 0],
            r"cnn\.center: \[100\.0, 0\.0\]: linear 100\.0 m/s is above the largest "
            r"control\.max_linear_m_s \(2\.0\)",
        ),
        ("center", [-2, 0], r"cnn\.center: \[-2\.0, 0\.0\]: linear -2\.0 m/s is negative"),
        (
            "center",
            [0.5, 50],
            r"cnn\.center: \[0\.5, 50\.0\]: angular 50\.0 rad/s is beyond the largest "
            r"control\.max_angular_rad_s \(4\.0\) in magnitude",
        ),
        # within the absolute bounds but beyond the configured ones (1 m/s, 1 rad/s)
        (
            "left",
            [1.5, 0],
            r"cnn\.left: \[1\.5, 0\.0\]: linear 1\.5 m/s is above control\.max_linear_m_s "
            r"\(1\.0\)",
        ),
        (
            "right",
            [0.3, -1.5],
            r"cnn\.right: \[0\.3, -1\.5\]: angular -1\.5 rad/s is beyond "
            r"control\.max_angular_rad_s \(1\.0\) in magnitude",
        ),
        ("center", [float("inf"), 0], r"cnn\.center\[0\]: inf is not finite"),
    ],
)
def test_cnn_commands_beyond_the_control_limits_are_refused(
    tmp_path: Path, key: str, value: list[float], message: str
) -> None:
    with pytest.raises(ConfigError, match=f"^{message}"):
        planner({"cnn": {key: value}})
    path = tmp_path / "c.yaml"
    path.write_text(f"cnn:\n  {key}: {value}\n".replace("inf", ".inf"))
    with pytest.raises(ConfigError, match=f"^{re.escape(str(path))}: {message}"):
        load_config(path)


def test_the_cnn_commands_follow_the_configured_limits() -> None:
    # Lowering the top speed below a class command needs the command lowered too.
    with pytest.raises(ConfigError, match=r"^cnn\.center: .* above control\.max_linear_m_s"):
        planner({"control": {"max_linear_m_s": 0.4}})
    cfg = planner(
        {
            "control": {"max_linear_m_s": 0.4, "max_angular_rad_s": 0.5},
            "cnn": {"center": [0.4, 0.0], "left": [0.2, -0.5], "right": [0.2, 0.5]},
        }
    )
    assert cfg.cnn.center == (0.4, 0.0)
    with pytest.raises(ConfigError, match=r"^left: \[2\.5, 0\.0\]: .* above the largest"):
        CnnControlConfig(left=(2.5, 0.0))


@pytest.mark.parametrize(
    ("tree", "message"),
    [
        # finding 3: each of these silently switched the obstacle stop off
        ({"camera": {"color": {"cx": float("inf")}}}, r"camera\.color\.cx: inf is not finite"),
        ({"camera": {"color": {"cx": float("-inf")}}}, r"camera\.color\.cx: -inf is not finite"),
        (
            {"camera": {"color": {"cx": 1e6}}},
            r"camera\.color\.cx: 1000000\.0 is outside the central half of the image \(160 to "
            r"480 px for width 640; a normalised value or one for another resolution\?\)",
        ),
        ({"camera": {"color": {"cx": 0.5}}}, r"camera\.color\.cx: 0\.5 is outside the central"),
        ({"camera": {"color": {"cx": 1280}}}, r"camera\.color\.cx: 1280\.0 is outside"),
        ({"camera": {"depth": {"cy": -3}}}, r"camera\.depth\.cy: -3\.0 is outside"),
        (
            {"camera": {"color": {"fx": 1e-300}}},
            r"camera\.color\.fx: 1e-300 is outside 0\.1 to 10 x width \(64 to 6400 px\)",
        ),
        ({"camera": {"color": {"fx": 0.6}}}, r"camera\.color\.fx: 0\.6 is outside 0\.1 to 10"),
        (
            {"camera": {"color": {"fy": 5000}}},
            r"camera\.color\.fy: 5000\.0 is outside 0\.1 to 10 x height \(48 to 4800 px\)",
        ),
        ({"camera": {"color": {"width": 1}}}, r"camera\.color\.width: 1 is below the minimum 16"),
        (
            {"camera": {"color": {"width": 10**9}}},
            r"camera\.color\.width: 1000000000 is above the maximum 16384",
        ),
        ({"lane": {"gain_rad_s_per_m": float("inf")}}, r"lane\.gain_rad_s_per_m: inf is not"),
        ({"lane": {"gain_rad_s_per_m": 50.0}}, r"lane\.gain_rad_s_per_m: 50\.0 is above the max"),
        (
            {"control": {"max_linear_accel_m_s2": float("inf")}},
            r"control\.max_linear_accel_m_s2: inf is not finite",
        ),
        (
            {"control": {"max_angular_accel_rad_s2": 1e9}},
            r"control\.max_angular_accel_rad_s2: 1000000000\.0 is above the maximum 100\.0",
        ),
        ({"obstacle": {"near_mm": 10**26}}, r"obstacle\.near_mm: 10{26} is above the max"),
        ({"obstacle": {"min_pixels": 10**11}}, r"obstacle\.min_pixels: 10{11} is above the max"),
        ({"control": {"max_linear_m_s": 10**400}}, r"control\.max_linear_m_s: 10{400} is not fin"),
        ({"planner": {"max_frozen_s": -1}}, r"planner\.max_frozen_s: -1\.0 is below the min"),
        ({"planner": {"max_frame_pixels": 10}}, r"planner\.max_frame_pixels: 10 is below the m"),
        # the backup's row gate and hold (vinenav.core.backup.row_gate, LaneMemory.hold)
        ({"cnn": {"gate": "max"}}, r"cnn\.gate: 'max' is not one of 'top', 'adjacent'"),
        (
            {"cnn": {"min_adjacent_mass": 0.4}},
            r"cnn\.min_adjacent_mass: 0\.4 is below the minimum 0\.5",
        ),
        (
            {"cnn": {"min_adjacent_mass": 1.5}},
            r"cnn\.min_adjacent_mass: 1\.5 is above the maximum 1\.0",
        ),
        ({"cnn": {"hold_s": -1}}, r"cnn\.hold_s: -1\.0 is below the minimum 0\.0"),
        ({"cnn": {"hold_s": 11}}, r"cnn\.hold_s: 11\.0 is above the maximum 10\.0"),
        ({"cnn": {"hold_s": float("nan")}}, r"cnn\.hold_s: nan is not a number"),
        ({"cnn": {"hold": 1}}, r"cnn\.hold: unknown key \(known keys: .*hold_s"),
    ],
)
def test_implausible_settings_are_refused_naming_the_key(
    tree: dict[str, object], message: str
) -> None:
    with pytest.raises(ConfigError, match=f"^{message}"):
        planner(tree)


def test_every_shipped_default_is_within_the_bounds() -> None:
    cfg = VinenavConfig()
    assert planner({}) == cfg
    assert cfg.planner.max_frozen_s == 0.5 and cfg.planner.max_frame_pixels == 4096 * 3072
    # A 1280 x 720 calibration with its own principal point is fine.
    hd = Intrinsics(width=1280, height=720, fx=910.0, fy=910.0, cx=640.5, cy=359.2)
    assert CameraConfig(color=hd).color.cx == 640.5
