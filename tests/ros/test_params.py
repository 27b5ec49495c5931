from __future__ import annotations

from pathlib import Path

import pytest

from vinenav.config import ConfigError
from vinenav.ros.params import (
    PARAMS_FILE,
    ROS1_CONFIG,
    ROS1_PARAMS_FILE,
    ParamState,
    apply_changes,
    flatten_tree,
    from_flat,
    from_flat_lenient,
    from_tree,
    load_params_file,
    nest,
    param_specs,
    param_values,
    params_yaml,
)


def test_specs_carry_help_limits_and_read_only() -> None:
    specs = {s.name: s for s in param_specs()}
    lin = specs["control.max_linear_m_s"]
    assert (lin.default, lin.kind, lin.constraints) == (1.0, float, ">= 0.0; <= 2.0")
    assert lin.description == "linear velocity at d = 0"
    assert lin.read_only is False
    assert specs["planner.mode"].constraints == "one of dual, depth, cnn"
    assert specs["obstacle.roi_x"].default == [0.0, 1.0]
    assert specs["obstacle.roi_x"].kind is tuple
    assert specs["camera.depth.fx"].default == pytest.approx(387.342498779297)
    assert specs["ros.cmd_topic"].read_only is True
    assert specs["ros.watchdog_timeout_s"].default == 0.5
    assert specs["ros.watchdog_timeout_s"].read_only is False


def test_flat_round_trip_of_a_subset() -> None:
    cfg = from_flat(
        {"control.max_linear_m_s": 0.6, "ros.cmd_type": "twist", "obstacle.roi_x": [0.2, 0.8]}
    )
    assert cfg.planner.control.max_linear_m_s == 0.6
    assert cfg.planner.obstacle.roi_x == (0.2, 0.8)
    assert cfg.ros.cmd_type == "twist"
    assert cfg.ros.watchdog_timeout_s == 0.5  # untouched: default
    assert param_values(cfg)["obstacle.roi_x"] == [0.2, 0.8]
    assert from_flat(param_values(cfg)) == cfg


def test_integer_for_a_float_is_fine() -> None:
    assert from_flat({"control.max_linear_m_s": 1}).planner.control.max_linear_m_s == 1.0


def test_bad_values_name_the_key() -> None:
    with pytest.raises(
        ConfigError, match=r"^control.max_linear_m_s: 5.0 is above the maximum 2.0$"
    ):
        from_flat({"control.max_linear_m_s": 5.0})
    with pytest.raises(
        ConfigError, match=r"^ros.cmd_type: 'twistz' is not one of 'twist_stamped', 'twist'$"
    ):
        from_flat({"ros.cmd_type": "twistz"})
    with pytest.raises(
        ConfigError, match=r"^ros.watchdog_timeout_s: expected a number, got 'soon'$"
    ):
        from_flat({"ros.watchdog_timeout_s": "soon"})
    with pytest.raises(ConfigError, match=r"^control.max_speed: unknown key"):
        from_flat({"control.max_speed": 1.0})
    with pytest.raises(
        ConfigError, match=r"^control.max_linear_m_s.x: 'max_linear_m_s' is a value"
    ):
        nest({"control.max_linear_m_s": 1.0, "control.max_linear_m_s.x": 2.0})


def test_apply_changes_refuses_startup_only_and_unknown() -> None:
    cfg = from_flat({})
    assert apply_changes(cfg, {"ros.pair_slop_s": 0.05}).ros.pair_slop_s == 0.05
    with pytest.raises(ConfigError, match=r"^ros.cmd_topic: can only be set at start-up"):
        apply_changes(cfg, {"ros.cmd_topic": "/x"})
    assert apply_changes(cfg, {"ros.cmd_topic": "/x"}, started=False).ros.cmd_topic == "/x"
    with pytest.raises(ConfigError, match=r"^nope.x: unknown parameter$"):
        apply_changes(cfg, {"nope.x": 1})


def test_lenient_keeps_the_good_section() -> None:
    cfg, err = from_flat_lenient({"control.max_linear_m_s": -1.0, "ros.cmd_type": "twist"})
    assert err == "control.max_linear_m_s: -1.0 is below the minimum 0.0"
    assert cfg.planner.control.max_linear_m_s == 1.0  # the default, until corrected
    assert cfg.ros.cmd_type == "twist"


def test_param_state_accepts_and_refuses() -> None:
    state = ParamState(param_values(from_flat({})))
    assert state.propose({"control.max_linear_m_s": 0.5}) is None
    assert state.config.planner.control.max_linear_m_s == 0.5
    assert state.propose({"control.max_linear_m_s": 3.0}) == (
        "control.max_linear_m_s: 3.0 is above the maximum 2.0"
    )
    assert state.flat["control.max_linear_m_s"] == 0.5  # refused: unchanged
    assert state.propose({"ros.queue_size": 9}) == (
        "ros.queue_size: can only be set at start-up (restart the node)"
    )
    assert state.propose({"x.y": 1}) == "x.y: unknown parameter"


def test_param_state_started_broken_can_be_fixed() -> None:
    flat = param_values(from_flat({}))
    flat["detector.far_ratio"] = 1.5
    state = ParamState(flat)
    assert state.error == "detector.far_ratio: 1.5 must be less than 1.0"
    # a valid change elsewhere is taken while still broken...
    assert state.propose({"control.max_linear_m_s": 0.7}) is None
    assert state.error is not None and state.flat["control.max_linear_m_s"] == 0.7
    # ...another bad value for the broken key is refused...
    assert (
        state.propose({"detector.far_ratio": 2.0})
        == "detector.far_ratio: 2.0 must be less than 1.0"
    )
    # ...and the fix clears the error, keeping the earlier change
    assert state.propose({"detector.far_ratio": 0.6}) is None
    assert state.error is None
    assert state.config.planner.detector.far_ratio == 0.6
    assert state.config.planner.control.max_linear_m_s == 0.7


def test_flatten_tree_and_arrays() -> None:
    import array

    tree = {"control": {"max_linear_m_s": 0.3}, "obstacle": {"roi_x": array.array("d", [0.1, 0.9])}}
    assert flatten_tree(tree) == {"control.max_linear_m_s": 0.3, "obstacle.roi_x": [0.1, 0.9]}


def test_shipped_params_file_loads_with_the_paper_defaults() -> None:
    tree = load_params_file(PARAMS_FILE)
    cfg = from_tree(tree)
    assert cfg.planner.control.max_linear_m_s == 1.0  # paper: 1 m/s
    assert cfg.planner.control.max_angular_rad_s == 1.0  # paper: 1 rad/s
    assert cfg.planner.camera.max_depth_mm == 8000  # paper: 0..8 m
    # relative: under __ns:=/robot they resolve to /robot/camera/camera/... and /robot/cmd_vel
    assert cfg.ros.depth_topic == "camera/camera/aligned_depth_to_color/image_raw"
    assert (cfg.ros.cmd_topic, cfg.ros.state_topic) == ("cmd_vel", "~/state")
    assert cfg.ros.cmd_type == "twist_stamped"
    assert cfg.ros.watchdog_timeout_s == 0.5
    # every key in the file is a parameter (from_tree refuses unknown keys too); the file is
    # regenerated with `python -m vinenav.ros.params` when the configuration grows
    names = {s.name for s in param_specs()}
    assert set(flatten_tree(tree)) <= names
    assert {"ros.cmd_type", "control.max_linear_m_s", "planner.model"} <= set(flatten_tree(tree))
    # the key matches the node in any namespace (``vinenav:`` would mean /vinenav only)
    assert PARAMS_FILE.read_text().startswith("/**:\n  ros__parameters:\n")
    assert PARAMS_FILE.read_text() == params_yaml()


def test_shipped_ros1_params_file_has_ros1s_defaults() -> None:
    """realsense2_camera's ROS 1 topics, ROS 1's private names, Twist (a Jackal's
    jackal_velocity_controller takes geometry_msgs/Twist); the planner as on ROS 2."""
    text = ROS1_PARAMS_FILE.read_text()
    assert text == params_yaml(ROS1_CONFIG, node_name=None)
    cfg = from_tree(load_params_file(ROS1_PARAMS_FILE))
    assert cfg.ros.depth_topic == "camera/aligned_depth_to_color/image_raw"
    assert cfg.ros.color_topic == "camera/color/image_raw"
    assert (cfg.ros.cmd_topic, cfg.ros.cmd_type) == ("cmd_vel", "twist")
    assert (cfg.ros.state_topic, cfg.ros.debug_image_topic) == ("~state", "~debug_image")
    assert cfg.planner == from_tree(load_params_file(PARAMS_FILE)).planner


def test_bounds_are_inclusive_ranges() -> None:
    specs = {s.name: s for s in param_specs()}
    assert specs["control.max_linear_m_s"].bounds == (0.0, 2.0)  # ge 0.0, le 2.0
    assert specs["detector.far_ratio"].bounds == (0.0, 1.0)  # gt, lt: the edges (floats)
    assert specs["camera.max_depth_mm"].bounds == (1, 65535)  # gt 0 on an int: 1
    assert specs["ros.queue_size"].bounds is None  # ge 1 only
    assert specs["ros.cmd_type"].bounds is None  # not a number


def test_params_file_layouts(tmp_path: Path) -> None:
    ros2 = tmp_path / "ros2.yaml"
    ros2.write_text("/**:\n  ros__parameters:\n    control: {max_linear_m_s: 0.2}\n")
    assert load_params_file(ros2) == {"control": {"max_linear_m_s": 0.2}}
    plain = tmp_path / "plain.yaml"
    plain.write_text("ros: {cmd_type: twist}\n")
    assert load_params_file(plain) == {"ros": {"cmd_type": "twist"}}
    bad = tmp_path / "bad.yaml"
    bad.write_text("vinenav:\n  ros__parameters: 3\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: vinenav.ros__parameters must be a mapping"):
        load_params_file(bad)


def test_params_yaml_comments_and_round_trip(tmp_path: Path) -> None:
    text = params_yaml(from_flat({"control.max_linear_m_s": 0.75}))
    assert "      max_linear_m_s: 0.75  # linear velocity at d = 0 (>= 0.0; <= 2.0)" in text
    assert (
        "      cmd_topic: cmd_vel  # velocity command topic (point it at a twist_mux / "
        "collision_monitor input) [start-up only]"
    ) in text
    path = tmp_path / "p.yaml"
    path.write_text(text)
    assert from_tree(load_params_file(path)).planner.control.max_linear_m_s == 0.75


def test_rcl_booleans_for_choice_words_become_the_words() -> None:
    # rcl's YAML 1.1 parser reads an unquoted `cue: off` as False, `first: on` would be True.
    assert from_flat({"cnn.cue": False}).planner.cnn.cue == "off"
    state = ParamState({**param_values(from_flat({})), "cnn.cue": False})
    assert state.error is None and state.config.planner.cnn.cue == "off"
    # No word of the key could have been that boolean: refused with the key named.
    with pytest.raises(ConfigError, match=r"^planner\.mode: "):
        from_flat({"planner.mode": True})
    with pytest.raises(ConfigError, match=r"^cnn\.cue: "):
        from_flat({"cnn.cue": True})
    # A boolean key stays a boolean.
    assert from_flat({"ros.start_enabled": False}).ros.start_enabled is False
