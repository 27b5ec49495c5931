"""``vinenav sim``: a one-episode run writes the figures and the report; errors are one line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vinenav.cli.main import main

pytestmark = pytest.mark.sim


def _config(tmp_path: Path) -> Path:
    cfg = tmp_path / "sim.yaml"
    cfg.write_text("sim:\n  image_scale: 0.5\n  rows_per_side: 1\n", encoding="utf-8")
    return cfg


def test_one_episode_writes_json_and_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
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
    assert "dual mode runs DEPTH-ONLY" in captured.err  # no model: said loudly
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
    for name in ("trajectories.png", "lateral.png", "overlay.gif", "summary.json"):
        assert (tmp_path / "rep" / name).stat().st_size > 0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--episodes", "0"], "ERROR: --episodes must be at least 1, got 0"),
        (["--sunlight", "1.5"], r"ERROR: --sunlight must be in [0, 1), got 1.5"),
        (["--vineyard", "mars"], "ERROR: unknown vineyard 'mars' (known: full_canopy"),
        (["--mode", "cnn", "--model", "none"], "ERROR: --mode cnn needs a CNN model: no CNN model"),
        (["--row-length", "1"], "ERROR: --row-length must be between 2 and 200 m, got 1.0"),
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
