"""The strict YAML loader: every error names the dotted key and the bad value."""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

import pytest
import yaml

from vinenav.config import (
    SECTIONS,
    ConfigError,
    apply_overrides,
    dump_yaml,
    from_mapping,
    load,
    parse_assignment,
    read_yaml,
    replace_path,
    replace_paths,
    sections_in,
    spec,
    to_mapping,
)
from vinenav.core.settings import ObstacleConfig, VinenavConfig, load_config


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
            r"detector\.far_ratoi: unknown key \(known keys: column_profile, core_ratio, "
            r"downsample, drop_capped, far_ratio,",
        ),
        (
            "colour: {}\n",
            r"colour: no such section \(known sections: autolabel, block, camera, cnn, "
            r"control, detector, lane, obstacle, perturb, planner, ros, row_end, sim, train\)",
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
        (
            "row_end:\n  bin_m: 1.0e-300\n",
            r"row_end\.bin_m: 1e-300 is below the minimum 0\.01",
        ),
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


# -- reading the file (issue 14: reliability review findings 10 and 11) ---------------------


def test_a_duplicate_key_is_refused_with_its_dotted_key_and_both_lines(tmp_path: Path) -> None:
    # Last-wins would turn this file's 0.5 m/s into 2.0 m/s without a word.
    text = "control:\n  max_linear_m_s: 0.5\ncontrol:\n  max_linear_m_s: 2.0\n"
    with pytest.raises(
        ConfigError,
        match=r"vinenav\.yaml: control: duplicate key \(lines 1 and 3\); each key may appear once",
    ):
        load_config(write(tmp_path, text))
    nested = "lane:\n  gain_rad_s_per_m: 0.5\n  enabled: true\n  gain_rad_s_per_m: 3\n"
    with pytest.raises(
        ConfigError, match=r"lane\.gain_rad_s_per_m: duplicate key \(lines 2 and 4\)"
    ):
        read_yaml(write(tmp_path, nested))
    with pytest.raises(
        ConfigError, match=r"control\.max_linear_m_s: duplicate key \(lines 1 and 1\)"
    ):
        read_yaml(write(tmp_path, "control: {max_linear_m_s: 0.5, max_linear_m_s: 2.0}\n"))


def test_merge_keys_may_be_overridden(tmp_path: Path) -> None:
    text = "sim:\n  a: &a {x: 1, y: 2}\n  b:\n    <<: *a\n    x: 3\n"
    assert read_yaml(write(tmp_path, text))["sim"]["b"] == {"x": 3, "y": 2}


@pytest.mark.parametrize(
    ("text", "value"),
    [("1e-3", 1e-3), ("5E+1", 50.0), ("-1.0e9", -1.0e9), ("1.0e300", 1.0e300), (".5e1", 5.0)],
)
def test_yaml_1_2_floats_are_numbers(tmp_path: Path, text: str, value: float) -> None:
    data = read_yaml(write(tmp_path, f"x: {text}\ny: 10\nz: 1.5\n"))
    assert data == {"x": value, "y": 10, "z": 1.5}
    assert type(data["y"]) is int  # integers stay integers
    assert parse_assignment(f"control.max_linear_accel_m_s2={text}")[1] == value


def test_yaml_1_2_booleans_only_true_and_false(tmp_path: Path) -> None:
    text = "a: off\nb: on\nc: yes\nd: no\ne: true\nf: False\n"
    data = read_yaml(write(tmp_path, text))
    assert data == {"a": "off", "b": "on", "c": "yes", "d": "no", "e": True, "f": False}
    # A choice named "off" reaches the key as the word, from a file and from --set.
    assert load_config(write(tmp_path, "cnn:\n  cue: off\n")).cnn.cue == "off"
    assert parse_assignment("cnn.cue=off")[1] == "off"


def test_an_exponent_float_configures_the_planner(tmp_path: Path) -> None:
    cfg = load_config(write(tmp_path, "control:\n  max_linear_accel_m_s2: 5E-1\n"))
    assert cfg.control.max_linear_accel_m_s2 == 0.5


def test_binary_or_latin1_files_name_the_file(tmp_path: Path) -> None:
    path = tmp_path / "bin.yaml"
    path.write_bytes(b"control:\n  max_linear_m_s: 0.5 # caf\xe9\n")
    with pytest.raises(ConfigError, match=r"bin\.yaml: not UTF-8 text \(byte 0xe9 at offset 36\)"):
        load_config(path)


def test_deep_nesting_names_the_file(tmp_path: Path) -> None:
    path = write(tmp_path, "a: " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ConfigError, match=r"vinenav\.yaml: not valid YAML \(nested too deeply\)"):
        load_config(path)


def test_a_huge_integer_names_the_file(tmp_path: Path) -> None:
    path = write(tmp_path, "obstacle:\n  near_mm: " + "1" * 5000 + "\n")
    with pytest.raises(ConfigError, match=r"vinenav\.yaml: not valid YAML \(Exceeds the limit"):
        load_config(path)


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path: Path) -> None:
    path = write(tmp_path, "# " + "x" * (1 << 20) + "\n")
    with pytest.raises(ConfigError, match=r"vinenav\.yaml: larger than 1048576 bytes"):
        load_config(path)
    small = write(tmp_path, "a: 1\n")  # 5 bytes: the limit is inclusive
    assert read_yaml(small, max_bytes=5) == {"a": 1}
    with pytest.raises(ConfigError, match=r"vinenav\.yaml: larger than 4 bytes"):
        read_yaml(small, max_bytes=4)


def test_a_long_list_stops_at_the_node_limit_quickly(tmp_path: Path) -> None:
    # 300k values (0.9 MB, under the size limit) took 16 s and 330 MB to parse in full.
    path = write(tmp_path, "obstacle:\n  roi_x: [" + ", ".join(["0"] * 300_000) + "]\n")
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=r"vinenav\.yaml: more than 10000 values"):
        load_config(path)
    assert time.perf_counter() - start < 5.0  # about 0.2 s; generous for a loaded machine


def test_devices_and_fifos_are_refused_without_reading(tmp_path: Path) -> None:
    # /dev/urandom used to hang: the whole "file" was read before parsing.
    with pytest.raises(ConfigError, match=r"^/dev/urandom: not a regular file"):
        load_config("/dev/urandom")
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)  # no writer: a plain open would block forever
    with pytest.raises(ConfigError, match=r"pipe\.yaml: not a regular file"):
        load_config(fifo)
    with pytest.raises(ConfigError, match=r"cannot read configuration file \(Is a directory\)"):
        load_config(tmp_path)


def test_python_tags_stay_refused(tmp_path: Path) -> None:
    marker = tmp_path / "marker"
    path = write(tmp_path, f"control: !!python/object/apply:os.system ['touch {marker}']\n")
    with pytest.raises(ConfigError, match=r"not valid YAML \(could not determine a constructor"):
        load_config(path)
    assert not marker.exists()


def test_top_level_must_be_a_mapping(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="the top level must be a mapping, got list"):
        read_yaml(write(tmp_path, "- 1\n- 2\n"))


def test_replace_path_validates() -> None:
    cfg = replace_path(VinenavConfig(), "control.max_linear_m_s", 0.6)
    assert cfg.control.max_linear_m_s == 0.6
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


# -- one loader for every section -------------------------------------------------------


def test_the_planner_section_owns_exactly_the_planners_keys() -> None:
    planner = SECTIONS["planner"]
    assert planner.at_root and planner.cls() is VinenavConfig
    assert planner.top_keys() == tuple(f.name for f in dataclasses.fields(VinenavConfig))
    # The others live under their own name, each validated by a config dataclass.
    for name in ("sim", "ros", "train", "autolabel", "perturb"):
        if name == "train":
            pytest.importorskip("torch")
        section = SECTIONS[name]
        assert section.top_keys() == (name,) and dataclasses.is_dataclass(section.cls())


def test_a_file_may_hold_sections_a_command_does_not_use(tmp_path: Path) -> None:
    path = write(tmp_path, "sim:\n  obstacle_offset_m: 0.3\n  vineyard: moon\n")
    # The planner commands leave sim: alone (its bad vineyard too) ...
    assert load(path, ["planner"])["planner"] == VinenavConfig()
    # ... and a command that uses it validates it, naming file, key and value.
    with pytest.raises(ConfigError, match=rf"^{path}: sim\.vineyard: 'moon' is not one of"):
        load(path, ["planner", "sim"])
    ok = write(tmp_path, "sim:\n  obstacle_offset_m: 0.3\ncontrol:\n  max_linear_m_s: 0.5\n")
    both = load(ok, ["planner", "sim"])
    assert both["sim"].obstacle_offset_m == 0.3 and both["planner"].control.max_linear_m_s == 0.5
    assert both.source == str(ok)
    assert both.gives("sim") and both.gives("control.max_linear_m_s")
    assert not both.gives("sim.camera") and not both.gives("control.max_angular_rad_s")


def test_a_key_of_no_section_is_refused_with_the_file_and_the_sections(tmp_path: Path) -> None:
    path = write(tmp_path, "control:\n  max_linear_m_s: 0.5\nsimulator:\n  vineyard: dormant\n")
    known = (
        "autolabel, block, camera, cnn, control, detector, lane, obstacle, perturb, planner, ros, "
        "row_end, sim, train"
    )
    message = f"{path}: simulator: no such section (known sections: {known})"
    for sections in (["planner"], ["sim"], ["planner", "ros"]):
        with pytest.raises(ConfigError) as info:
            load(path, sections)
        assert str(info.value) == message
    with pytest.raises(ConfigError, match=rf"^{path}: simulator: no such section"):
        sections_in(path)
    assert sections_in(write(tmp_path, "ros:\n  queue_size: 2\nlane: {}\n")) == ["planner", "ros"]


def test_an_unknown_section_name_is_a_programming_error() -> None:
    with pytest.raises(ValueError, match=r"no configuration section 'simulator'"):
        load(None, ["simulator"])


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("control.max_angular_rad_s=2", ("control.max_angular_rad_s", 2)),
        ("planner.mode=depth", ("planner.mode", "depth")),
        ("planner.model=none", ("planner.model", "none")),  # YAML's null is ~ or null
        ("obstacle.roi_x=[0.2, 0.8]", ("obstacle.roi_x", [0.2, 0.8])),
        ("obstacle.enabled=false", ("obstacle.enabled", False)),
        ("planner.model=a=b.onnx", ("planner.model", "a=b.onnx")),
        ("planner.model=", ("planner.model", "")),
    ],
)
def test_assignments_read_the_value_as_yaml(text: str, expected: tuple[str, object]) -> None:
    assert parse_assignment(text) == expected


@pytest.mark.parametrize("text", ["control.max_linear_m_s", "=1", "control..x=1", ".x=1"])
def test_a_malformed_assignment_is_refused(text: str) -> None:
    with pytest.raises(ConfigError, match=r"expected dotted\.key=value"):
        parse_assignment(text)


def test_overrides_are_validated_like_the_file() -> None:
    base = load(None, ["planner", "sim"])
    done = apply_overrides(
        base,
        [("control.max_angular_rad_s", 2), ("planner.mode", "depth"), ("sim.vineyard", "dormant")],
    )
    assert done["planner"].control.max_angular_rad_s == 2.0
    assert done["planner"].planner.mode == "depth" and done["sim"].vineyard == "dormant"
    assert done.gives("sim.vineyard") and not base.gives("sim.vineyard")
    # Two keys of one section are applied together: min and max may move past each other.
    lane = apply_overrides(base, [("lane.min_range_m", 6), ("lane.max_range_m", 10)])
    assert (lane["planner"].lane.min_range_m, lane["planner"].lane.max_range_m) == (6.0, 10.0)
    for pair, message in [
        (("control.max_angular_rad_s", 9), "control.max_angular_rad_s: 9.0 is above the maximum"),
        (("control.speed", 1), r"control\.speed: unknown key \(known keys: max_angular_accel"),
        (("sim.robot.wheels", 4), r"sim\.robot\.wheels: unknown key \(known keys: latency_s"),
        (("planner.mode", "fast"), "planner.mode: 'fast' is not one of 'dual', 'depth', 'cnn'"),
        (("control", 1), "control: a section, not a value"),
        (("sim", 1), "sim: a section, not a value"),
        (("control.max_linear_m_s.x", 1), "control.max_linear_m_s: a value, not a section"),
        (("simulator.vineyard", "x"), "simulator: no such section"),
        (("ros.cmd_type", "twist"), r"ros\.cmd_type: the 'ros' section is not used here \(used: "),
    ]:
        with pytest.raises(ConfigError, match=f"^{message}"):
            apply_overrides(base, [pair])


def test_load_applies_overrides_after_the_file(tmp_path: Path) -> None:
    path = write(tmp_path, "control:\n  max_angular_rad_s: 2.0\n")
    loaded = load(path, ["planner"], [("control.max_angular_rad_s", 3)])
    assert loaded["planner"].control.max_angular_rad_s == 3.0
    assert replace_paths(VinenavConfig(), {}) == VinenavConfig()


def test_set_values_are_read_by_the_same_rules() -> None:
    assert parse_assignment("control.max_linear_accel_m_s2=5E-1") == (
        "control.max_linear_accel_m_s2",
        0.5,
    )
    with pytest.raises(ConfigError, match=r"^sim\.x: a: duplicate key \(lines 1 and 1\)"):
        parse_assignment("sim.x={a: 1, a: 2}")
    with pytest.raises(ConfigError, match=r"^sim\.x: '\[\[\[.*' is not a YAML value"):
        parse_assignment("sim.x=" + "[" * 5000)
