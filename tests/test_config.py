"""The strict YAML loader: every error names the dotted key and the bad value."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from vinenav.config import (
    ConfigError,
    dump_yaml,
    from_mapping,
    load,
    read_yaml,
    replace_path,
    spec,
    to_mapping,
)
from vinenav.core.settings import ObstacleConfig, VinenavConfig


def load_config(path: Path | None = None) -> VinenavConfig:
    """The planner sections of a file, as every planner command loads them."""
    cfg: VinenavConfig = load(path, ["planner"])["planner"]
    return cfg


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "vinenav.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_defaults_are_the_paper_values() -> None:
    cfg = load_config()
    assert cfg.control.max_linear_m_s == 1.0 and cfg.control.max_angular_rad_s == 1.0
    assert cfg.camera.max_depth_mm == 8000
    assert (cfg.camera.depth.width, cfg.camera.depth.height) == (640, 480)
    assert cfg.camera.depth.fx == 387.342498779297  # Table 4, depth
    assert cfg.camera.color.fy == 617.789978027344  # Table 4, colour


def test_defaults_round_trip_through_yaml() -> None:
    cfg = VinenavConfig()
    again = from_mapping(VinenavConfig, yaml.safe_load(dump_yaml(cfg)))
    assert again == cfg


def test_commented_yaml_reads_back(tmp_path: Path) -> None:
    cfg = replace_path(VinenavConfig(), "planner.model", "it's: odd # name")
    text = dump_yaml(cfg, comments=True)
    assert from_mapping(VinenavConfig, yaml.safe_load(text)) == cfg
    assert "  model: 'it''s: odd # name'  # ONNX model" in text


def test_file_overrides(tmp_path: Path) -> None:
    path = write(tmp_path, "control:\n  max_linear_m_s: 0.5\nobstacle:\n  roi_x: [0.2, 0.8]\n")
    cfg = load_config(path)
    assert cfg.control.max_linear_m_s == 0.5
    assert cfg.obstacle.roi_x == (0.2, 0.8)  # lists become tuples: configs stay immutable
    assert cfg.detector == VinenavConfig().detector


def test_integer_for_a_float_is_accepted(tmp_path: Path) -> None:
    cfg = load_config(write(tmp_path, "control:\n  max_linear_m_s: 1\n"))
    assert cfg.control.max_linear_m_s == 1.0 and isinstance(cfg.control.max_linear_m_s, float)


def test_empty_file_gives_the_defaults(tmp_path: Path) -> None:
    assert load_config(write(tmp_path, "")) == VinenavConfig()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "detector:\n  far_ratoi: 0.5\n",
            r"detector\.far_ratoi: unknown key \(known keys: column_profile, downsample, "
            r"far_ratio,",
        ),
        (
            "colour: {}\n",
            r"colour: no such section \(known sections: autolabel, camera, cnn, control, "
            r"detector, lane, obstacle, perturb, planner, ros, sim, train\)",
        ),
        (
            "control:\n  max_linear_m_s: fast\n",
            r"control\.max_linear_m_s: expected a number, got 'fast'",
        ),
        ("detector:\n  far_ratio: 1.7\n", r"detector\.far_ratio: 1\.7 must be less than 1\.0"),
        (
            "detector:\n  min_area_fraction: -0.1\n",
            r"detector\.min_area_fraction: -0\.1 is below the minimum 0\.0",
        ),
        (
            "control:\n  max_angular_rad_s: 9\n",
            r"control\.max_angular_rad_s: 9\.0 is above the maximum 4\.0",
        ),
        ("camera:\n  depth:\n    fx: -1\n", r"camera\.depth\.fx: -1\.0 must be greater than 0"),
        ("obstacle:\n  near_mm: true\n", r"obstacle\.near_mm: expected an integer, got True"),
        ("obstacle:\n  near_mm: 1.5\n", r"obstacle\.near_mm: expected an integer, got 1\.5"),
        ("obstacle:\n  enabled: 1\n", r"obstacle\.enabled: expected true or false, got 1"),
        ("obstacle:\n  roi_x: [0.1]\n", r"obstacle\.roi_x: expected 2 values, got 1"),
        ("obstacle:\n  roi_x: 0.1\n", r"obstacle\.roi_x: expected a list, got 0\.1"),
        (
            "obstacle:\n  roi_x: [0.6, 0.3]\n",
            r"obstacle\.roi_x: \[0\.6, 0\.3\] must satisfy 0 <= low < high <= 1",
        ),
        ("planner:\n  mode: fast\n", r"planner\.mode: 'fast' is not one of 'dual', 'depth', 'cnn'"),
        ("planner:\n  model: 3\n", r"planner\.model: expected a string, got 3"),
        ("control: 5\n", r"control: expected a mapping, got 5"),
        ("control:\n  max_linear_m_s: .nan\n", r"control\.max_linear_m_s: nan is not a number"),
    ],
)
def test_bad_values_name_the_key_and_value(tmp_path: Path, text: str, message: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ConfigError, match=rf"^{path}: {message}"):
        load_config(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"nope\.yaml: configuration file not found"):
        load_config(tmp_path / "nope.yaml")


def test_not_yaml(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"vinenav\.yaml: not valid YAML"):
        read_yaml(write(tmp_path, "control: [1, 2\n"))


def test_top_level_must_be_a_mapping(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="the top level must be a mapping, got list"):
        read_yaml(write(tmp_path, "- 1\n- 2\n"))


def test_replace_path_validates() -> None:
    cfg = replace_path(VinenavConfig(), "control.max_linear_m_s", 0.4)
    assert cfg.control.max_linear_m_s == 0.4
    with pytest.raises(
        ConfigError, match=r"control\.max_linear_m_s: 5\.0 is above the maximum 2\.0"
    ):
        replace_path(VinenavConfig(), "control.max_linear_m_s", 5.0)
    with pytest.raises(ConfigError, match=r"control\.speed: unknown key"):
        replace_path(VinenavConfig(), "control.speed", 1.0)


def test_optional_fields_and_open_tuples() -> None:
    @dataclasses.dataclass(frozen=True)
    class Extra:
        limit: float | None = spec(None, "optional", ge=0.0)
        names: tuple[str, ...] = spec(("a",), "any number of names")

    assert from_mapping(Extra, {"limit": None, "names": ["x", "y"]}) == Extra(None, ("x", "y"))
    assert from_mapping(Extra, {"limit": 2}).limit == 2.0
    with pytest.raises(ConfigError, match=r"extra\.names\[1\]: expected a string, got 2"):
        from_mapping(Extra, {"names": ["x", 2]}, prefix="extra")
    with pytest.raises(ConfigError, match=r"extra\.limit: -1\.0 is below the minimum 0\.0"):
        from_mapping(Extra, {"limit": -1}, prefix="extra")


def test_list_defaults_are_refused() -> None:
    with pytest.raises(TypeError, match="use tuples for sequence defaults"):
        spec([1, 2])


def test_to_mapping_is_plain() -> None:
    data = to_mapping(ObstacleConfig())
    assert data["roi_x"] == [0.0, 1.0] and data["near_mm"] == 800
