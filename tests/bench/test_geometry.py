"""The "geometry" section: judging, scoring, and the files path through ``vinenav window``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from vinenav.bench import SECTIONS, geometry
from vinenav.cli import main as cli
from vinenav.core.settings import VinenavConfig


def _truth(washed: bool = False, obstacle: dict | None = None) -> dict:
    return {"target_u": [300.0, 310.0], "washed": washed, "obstacle": obstacle}


def _record(window: dict | None, source: str = "depth", moving: bool = True) -> dict:
    speed = 0.5 if moving else 0.0
    return {
        "window": window,
        "command": {"linear": speed, "angular": 0.0, "source": source, "reason": source},
    }


def _window(x: int, w: int) -> dict:
    return {"x": x, "y": 200, "w": w, "h": 40, "area": w * 40}


def test_a_window_is_judged_by_its_centre_against_the_target_interval() -> None:
    # Columns 280..319: centre 299.5 in pixel-centre coordinates, 0.5 px short of 300.
    out = geometry.judge(_truth(), _record(_window(280, 40)), 0.8)
    assert out["kind"] == "normal" and out["error_px"] == pytest.approx(0.5)
    assert geometry.judge(_truth(), _record(_window(295, 20)), 0.8)["error_px"] == 0.0
    far = geometry.judge(_truth(), _record(_window(400, 20)), 0.8)
    assert far["error_px"] == pytest.approx(409.5 - 310.0)


def test_score_counts_each_figure() -> None:
    near = {"kind": "box", "distance_m": 0.6, "pixels": 50_000}
    hidden = {"kind": "box", "distance_m": 0.6, "pixels": 10}
    far = {"kind": "person", "distance_m": 2.0, "pixels": 9_000}
    truths = [_truth(), _truth(), _truth(), _truth(True), _truth(True)]
    truths += [_truth(obstacle=near), _truth(obstacle=hidden), _truth(obstacle=far)]
    records = [
        _record(_window(290, 20)),  # on target
        _record(_window(380, 20)),  # 79.5 px off: neither within 40 nor off by > 80
        _record(None, "obstacle", moving=False),  # a false obstacle stop
        _record(None, moving=False),  # washed, rejected
        _record(_window(290, 20)),  # washed, a window: not rejected
        _record(_window(290, 20)),  # a near obstacle driven at: missed
        _record(_window(290, 20)),  # out of view: not counted as missed
        _record(None, "obstacle", moving=False),  # a far one, stopped
    ]
    scene = {
        "end": "open", "sky": "invalid", "grade": 0.0, "height_m": 0.5, "yaw_deg": 3.0,
        "offset_m": 0.1, "pitch_deg": 1.0, "roll_deg": 0.0, "row_length_m": 40.0,
        "spacing_m": 2.5, "canopy_top_m": 1.8, "washout": "none", "holes": [],
    }  # fmt: skip
    out = geometry.score(truths, records, [scene] * len(truths), 0.8)
    assert out["normal_frames"] == 3
    assert out["within_40px"] == pytest.approx(1 / 3)
    assert out["off_80px"] == pytest.approx(1 / 3)  # the false stop has no window
    assert out["false_obstacle_stops"] == pytest.approx(1 / 3)
    assert (out["washed_frames"], out["washout_rejected"]) == (2, 0.5)
    assert out["obstacles_within_stop_distance"] == 1 and out["missed_obstacles"] == 1
    assert out["obstacles_out_of_view"] == 1
    assert out["obstacles_beyond_stop_distance"]["1.5-3.1 m"] == {"frames": 1, "stopped": 1.0}
    assert out["normal_frames_without_window_by_reason"] == {"obstacle": 1}
    assert out["by"]["row_end"]["sky invalid"]["frames"] == 3
    with pytest.raises(ValueError, match="8 truths, 7 records and 8 scenes"):
        geometry.score(truths, records[:-1], [scene] * 8, 0.8)


def test_the_planner_runs_as_vinenav_window_on_the_depth_intrinsics() -> None:
    cfg = geometry.window_config()
    assert cfg.camera.aligned is False and cfg.planner.mode == "depth"
    assert cfg.detector == VinenavConfig().detector  # measured, not tuned
    paper = geometry.paper_config()
    assert paper.lane.gain_rad_s_per_m == 0.0 and paper.detector.sky_cut is False
    assert "geometry" in SECTIONS


def test_the_files_scored_after_vinenav_window_give_the_sections_figures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    paths, truth = geometry.write_scenes(tmp_path, n=4, seed=3)
    assert [p.name for p in paths] == [geometry.frame_name(i) for i in range(4)]
    doc = json.loads(truth.read_text(encoding="utf-8"))
    assert doc["intrinsics"]["fx"] == VinenavConfig().camera.depth.fx
    argv = ["window", "--set", "camera.aligned=false", *map(str, paths), "--json"]
    assert cli.main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    from_files = geometry.score_files(truth, lines, 0.8)
    cfg = geometry.window_config()
    in_process = geometry.run(geometry.scenes(4, 3), {"d": cfg}, cfg.camera.depth)["d"]
    same = {k: v for k, v in from_files.items() if not (isinstance(v, float) and math.isnan(v))}
    assert same == {k: v for k, v in in_process.items() if k in same}
    with pytest.raises(ValueError, match="no window record for 1 frame"):
        geometry.score_files(truth, lines[:3], 0.8)


def test_the_command_writes_and_scores(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "scenes"
    assert cli.main(["bench", "geometry", "--write", str(out), "--scenes", "2"]) == 0
    assert "wrote 2 depth PNGs" in capsys.readouterr().out
    # Written again: the scenes there are kept unless --overwrite is given.
    before = (out / "geometry_0000.png").read_bytes()
    assert cli.main(["bench", "geometry", "--write", str(out), "--scenes", "2"]) == 1
    assert "geometry_0000.png exists; pass --overwrite" in capsys.readouterr().err
    assert (out / "geometry_0000.png").read_bytes() == before
    argv = ["bench", "geometry", "--write", str(out), "--scenes", "2", "--overwrite"]
    assert cli.main(argv) == 0
    capsys.readouterr()
    assert cli.main(["bench", "geometry", "--score", str(out / "truth.json"), "nope.jsonl"]) == 1
    assert "nope.jsonl: no such file" in capsys.readouterr().err
    assert cli.main(["bench", "geometry", "--scenes", "0"]) == 1
    assert "--scenes 0: must be at least 1" in capsys.readouterr().err
