"""``vinenav sim``: a one-episode run writes the figures and the report; errors are one line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vinenav.cli.main import main

pytestmark = pytest.mark.sim


def _config(tmp_path: Path) -> Path:
    cfg = tmp_path / "sim.yaml"
    text = "sim:\n  image_scale: 0.5\n  rows_per_side: 1\n  camera:\n    max_depth_mm: 7000\n"
    cfg.write_text(text, encoding="utf-8")
    return cfg


def test_one_episode_writes_json_and_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], caplog: pytest.LogCaptureFixture
) -> None:
    out = tmp_path / "sim.json"
    rc = main(
        [
            "sim", "--episodes", "1", "--row-length", "7", "--model", "none", "--seed", "3",
            "--config", str(_config(tmp_path)), "--json", str(out),
            "--report", str(tmp_path / "rep"), "--quiet",
        ]
    )  # fmt: skip
    assert rc == 0
    captured = capsys.readouterr()
    # no model: said loudly, in the log and in the summary
    assert "no CNN model (model: none): dual mode runs DEPTH-ONLY" in caplog.messages
    assert "DEPTH-ONLY: no CNN model (model: none)" in captured.out
    assert f"report: {tmp_path / 'rep'}/" in captured.out
    r = json.loads(out.read_text())
    assert r["mode"] == "dual" and r["mode_effective"] == "depth"
    assert r["classifier"] == {
        "model": "none",
        "loaded": False,
        "warning": "no CNN model (model: none)",
    }
    t = r["total"]
    assert t["episodes"] == 1 and len(r["per_episode"]) == 1
    keys = ("rows_completed", "collisions", "lateral_rms_m", "lateral_max_m", "heading_rms_deg")
    keys += ("source_share", "obstacle_stops", "min_obstacle_distance_m", "planner_rate_hz")
    assert set(keys) <= set(t)
    assert r["sim_config"]["row_length_m"] == 7.0 and r["sim_config"]["image_scale"] == 0.5
    # The file's sim.camera differs from the planner's: kept, warned about, both written.
    assert r["sim_config"]["camera"]["max_depth_mm"] == 7000
    assert r["planner_camera"]["max_depth_mm"] == 8000
    assert r["camera_warning"].startswith("sim.camera differs from the planner's camera")
    assert r["camera_warning"] in caplog.messages
    assert f"WARNING: {r['camera_warning']}" in captured.out
    for name in ("trajectories.png", "lateral.png", "row_end.png", "overlay.gif", "summary.json"):
        assert (tmp_path / "rep" / name).stat().st_size > 0


def test_all_presets_in_turn_with_row_end_figures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sim.json"
    rc = main(
        [
            "sim", "--episodes", "2", "--row-length", "7", "--model", "none",
            "--vineyard", "all", "--config", str(_config(tmp_path)), "--json", str(out),
            "--quiet",
        ]
    )  # fmt: skip
    assert rc == 0
    r = json.loads(out.read_text())
    assert r["vineyard"] == ["full_canopy", "young_leaves", "dormant", "tall_trellis_red_soil"] + [
        "sparse_gravel"
    ]
    assert [e["vineyard"] for e in r["per_episode"]] == ["full_canopy", "young_leaves"]
    assert sorted(r["total"]["by_vineyard"]) == ["full_canopy", "young_leaves"]
    row_end = r["total"]["row_end"]
    assert row_end["episodes"] == 2 and row_end["trigger_m"] == 4.0
    assert set(r["per_episode"][0]["row_end"]) >= {"events", "event_truth_m", "event_error_m"}
    assert "row end: one event in " in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--episodes", "0"], "ERROR: --episodes must be at least 1, got 0"),
        # the flags are dotted keys of the config: its dataclasses' limits speak
        (["--sunlight", "1.5"], "ERROR: sim.sensor.sunlight_share: 1.5 must be less than 1.0"),
        (
            ["--vineyard", "mars"],
            "ERROR: --vineyard 'mars' is not one of 'full_canopy', 'young_leaves', 'dormant', "
            "'tall_trellis_red_soil', 'sparse_gravel', 'all'",
        ),
        (
            ["--mode", "cnn", "--model", "none"],
            "ERROR: mode cnn needs a CNN model, and the model is 'none'",
        ),
        (["--row-length", "300"], "ERROR: sim.row_length_m: 300.0 is above the maximum 200.0"),
        (["--set", "sim.rows_per_side=9"], "ERROR: --set: sim.rows_per_side: 9 is above the"),
        (["--set", "ros.cmd_type=twist"], "ERROR: --set: ros.cmd_type: the 'ros' section is not"),
        (["--skip", "2"], "ERROR: --skip needs --block ROWS"),
        (
            ["--sunlight", "0.5", "--sunlight-burst-frames", "0"],
            "ERROR: --sunlight-burst-frames must be at least 1 frame, got 0",
        ),
        (
            ["--sunlight-burst-frames", "100"],
            "ERROR: --sunlight-burst-frames needs sunlight: --sunlight SHARE above 0",
        ),
        (
            ["--sunlight", "0.5", "--sunlight-burst-frames", "200000"],
            "ERROR: sim.sensor.sunlight_burst_frames: 200000.0 is above the maximum 100000.0",
        ),
        (["--first", "right"], "ERROR: --first needs --block ROWS"),
        (["--block", "0"], "ERROR: --block must be at least 1 row, got 0"),
        (["--block", "2", "--obstacle"], "ERROR: --obstacle is for single rows: a block run has"),
        (["--through-ros2"], "ERROR: --through-ros2 needs --block ROWS"),
        (
            ["--block", "2", "--through-ros2", "--report", "r"],
            "ERROR: --report is for the in-process block run, not --through-ros2",
        ),
        (
            ["--block", "2", "--through-ros2", "--vineyard", "all"],
            "ERROR: --vineyard all is for in-process runs: give --through-ros2 one preset",
        ),
        (
            ["--block", "2", "--set", "sim.block.end=never"],
            "ERROR: --set: sim.block.end: 'never' is not one of 'last_row', 'stop'",
        ),
        (["--block", "2", "--skip", "0"], "ERROR: block.skip: 0 is below the minimum 1"),
        (
            ["--block", "2", "--headland-m", "3"],
            "ERROR: block.headland_m: 3.0 is below the minimum",
        ),
    ],
)
def test_errors_are_one_line(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["sim", *args, "--quiet"]) == 1
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err


def test_bad_sim_config_key_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("sim:\n  control_rate_hz: -1\n", encoding="utf-8")
    assert main(["sim", "--config", str(cfg), "--quiet"]) == 1
    assert f"{cfg}: sim.control_rate_hz: -1.0 must be greater than 0.0" in capsys.readouterr().err
