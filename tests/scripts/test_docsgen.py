"""scripts/docsgen.py: tables from results files, "not measured yet", the YAML references."""

from __future__ import annotations

import json
import re
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

DOCS = Path(__file__).resolve().parents[2] / "docs"


def record(results: dict[str, Any], **extra: Any) -> dict[str, Any]:
    base = {
        "command": "vinenav sim --episodes 20 --seed 100",
        "machine": {"cpu": "Test CPU", "cores": 2, "load_average_before": 0.25},
        "date": "2026-12-15T10:00:00+00:00",
        "commit": {"sha": "0123456789abcdef", "dirty": False},
        "results": results,
    }
    return {**base, **extra}


def sim_total(rows: int, episodes: int, collisions: int, rms: float) -> dict[str, Any]:
    return {
        "total": {
            "episodes": episodes,
            "rows_completed": rows,
            "collisions": collisions,
            "lateral_rms_m": rms,
        }
    }


def row_of(table: str, start: str) -> str:
    (line,) = [ln for ln in table.splitlines() if ln.startswith(f"| {start}")]
    return line


def test_every_figure_without_a_file_reads_not_measured_yet(docsgen: ModuleType) -> None:
    table = docsgen.overview_table({}, "docs/results/")
    body = table.splitlines()[2:]
    assert len(body) == len(docsgen.ROWS)
    assert all("| not measured yet |" in ln for ln in body)
    assert "](" not in table  # no link to a file that is not there


def test_a_simulation_row_reads_its_file_and_judges_the_goal(docsgen: ModuleType) -> None:
    good = record(sim_total(20, 20, 0, 0.0634))
    table = docsgen.overview_table({"sim-dual": good}, "docs/results/")
    assert row_of(table, "simulator, dual mode (depth + CNN)") == (
        "| simulator, dual mode (depth + CNN), 20 episodes | 20/20 rows, 0 collisions, "
        "lateral RMS 0.063 m | all rows, 0 collisions, RMS <= 0.10 m | yes | "
        "[2026-12-15](docs/results/sim-dual.json) |"
    )
    too_wide = record(sim_total(20, 20, 0, 0.12))
    table = docsgen.overview_table({"sim-dual": too_wide}, "")
    assert "| **no** | [2026-12-15](sim-dual.json) |" in row_of(table, "simulator, dual mode (")
    one_lost = record(sim_total(19, 20, 1, 0.05))
    table = docsgen.overview_table({"sim-dual": one_lost}, "")
    assert "19/20 rows, 1 collisions" in row_of(table, "simulator, dual mode (")
    assert "| **no** |" in row_of(table, "simulator, dual mode (")


def test_the_row_end_table_per_preset_and_in_all(docsgen: ModuleType) -> None:
    assert docsgen.results_row_end({}) == (
        "*not measured yet*: `bash scripts/measure.sh sim-row-end` writes it."
    )
    spread = {"median": 0.12, "mean": 0.1, "min": -0.05, "max": 0.3, "p90_abs": 0.25}
    fired = {"median": 3.61, "mean": 3.6, "min": 3.42, "max": 3.8, "p90_abs": 3.7}
    row_end = {
        "episodes": 10,
        "reached": 10,
        "one_event": 9,
        "missed": 1,
        "several_events": 0,
        "not_reached": 0,
        "event_error_m": spread,
        "event_truth_m": fired,
        "frame_error_rms_m": 0.214,
        "false_frames": 2,
    }
    never = {**row_end, "one_event": 0, "missed": 0, "not_reached": 10, "event_error_m": None}
    never = {**never, "event_truth_m": None, "frame_error_rms_m": None}
    total = {
        "row_end": row_end,
        "by_vineyard": {"dormant": {"row_end": never}, "full_canopy": {"row_end": row_end}},
    }
    text = docsgen.results_row_end({"sim-row-end": record({"total": total})})
    assert row_of(text, "dormant") == "| dormant | 0/10 | 0 | 0 | 10 | - | - | - | - | 2 |"
    assert row_of(text, "**all**") == (
        "| **all** | 9/10 | 1 | 0 | 0 | +0.12 | 0.25 | 3.61 (3.42-3.80) | 0.21 | 2 |"
    )
    assert "- [`sim-row-end.json`](sim-row-end.json): `vinenav sim" in text


def test_the_depth_speed_row(docsgen: ModuleType) -> None:
    r = record({"fps": 2677.4, "median_ms": 0.374, "without_lane_centring": {"fps": 5500.2}})
    table = docsgen.overview_table({"bench-depth": r}, "")
    line = row_of(table, "Planner.step, depth mode")
    assert "| 2,677 frames/s (0.374 ms median; 5,500 without lane centring) |" in line
    assert "| >= 2,000 frames/s | yes |" in line


def test_a_file_missing_a_figure_names_the_file_and_the_key(docsgen: ModuleType) -> None:
    broken = record({"mode": "dual"})
    with pytest.raises(docsgen.DocsError, match=r"sim-dual\.json: results\.total not found"):
        docsgen.overview_table({"sim-dual": broken}, "")


def test_load_results_checks_the_five_keys(docsgen: ModuleType, tmp_path: Path) -> None:
    (tmp_path / "sim-quick.json").write_text(json.dumps(record({"total": {}})), "utf-8")
    assert list(docsgen.load_results(tmp_path)) == ["sim-quick"]
    (tmp_path / "bad.json").write_text(json.dumps({"results": {}, "date": "x"}), "utf-8")
    with pytest.raises(
        docsgen.DocsError, match=r"bad\.json: missing key\(s\) command, machine, commit"
    ):
        docsgen.load_results(tmp_path)
    (tmp_path / "bad.json").write_text("{", "utf-8")
    with pytest.raises(docsgen.DocsError, match=r"bad\.json: not valid JSON"):
        docsgen.load_results(tmp_path)


def test_provenance_names_command_date_commit_and_machine(docsgen: ModuleType) -> None:
    text = docsgen.provenance(
        "sim-dual", record({}, commit={"sha": "abcdef0123456", "dirty": True})
    )
    assert text.splitlines() == [
        "- [`sim-dual.json`](sim-dual.json): `vinenav sim --episodes 20 --seed 100`",
        "    - 2026-12-15T10:00:00+00:00, commit abcdef0123 (with local changes)",
        "    - Test CPU, 2 cores, load average 0.2 before the run",
    ]


def test_readme_table_replaced_between_the_markers(docsgen: ModuleType) -> None:
    text = f"intro\n{docsgen.MARK_START}\nold table\n{docsgen.MARK_END}\nafter\n"
    assert docsgen.with_table(text, "| new |") == (
        f"intro\n{docsgen.MARK_START}\n| new |\n{docsgen.MARK_END}\nafter\n"
    )
    with pytest.raises(docsgen.DocsError, match="markers"):
        docsgen.with_table("no markers here", "| new |")


def test_yaml_keys_reads_dotted_keys_values_and_comments(docsgen: ModuleType) -> None:
    text = (
        "camera:  # The camera.\n"
        "  depth:  # depth stream\n"
        "    width: 640  # image width in pixels\n"
        "  aligned: true  # aligned to colour\n"
        "cnn:\n"
        "  left: [0.3, -0.5]  # turn right\n"
    )
    assert docsgen.yaml_keys(text) == [
        ("camera", "", "The camera.", True),
        ("camera.depth", "", "depth stream", True),
        ("camera.depth.width", "640", "image width in pixels", False),
        ("camera.aligned", "true", "aligned to colour", False),
        ("cnn", "", "", True),
        ("cnn.left", "[0.3, -0.5]", "turn right", False),
    ]
    ros = "vinenav:\n  ros__parameters:\n    ros:\n      pair_slop_s: 0.02  # slop\n"
    assert docsgen.yaml_keys(ros, skip=2) == [
        ("ros", "", "", True),
        ("ros.pair_slop_s", "0.02", "slop", False),
    ]
    with pytest.raises(docsgen.DocsError, match=r"line 2 is not 'key: value  # comment'"):
        docsgen.yaml_keys("camera:\n  - a list item\n")


def test_the_references_read_the_real_sources(docsgen: ModuleType) -> None:
    config = {k: v for k, v, _, _ in docsgen.yaml_keys(docsgen.config_yaml())}
    assert config["control.max_linear_m_s"] == "1.0"  # the paper's 1 m/s
    assert config["detector.far_ratio"] == "0.5"
    ros = {k: v for k, v, _, _ in docsgen.yaml_keys(docsgen.ROS_PARAMS.read_text(), skip=2)}
    assert ros["ros.pair_slop_s"] == "0.02"
    assert ros["control.max_linear_m_s"] == "1.0"
    cli = docsgen.cli_reference()
    assert "## `vinenav sim`" in cli and "--episodes EPISODES" in cli
    assert "### `vinenav dataset synth`" in cli
    assert "| `vinenav.core.planner` |" in docsgen.modules_reference()


def test_placeholders_are_expanded_and_unknown_ones_refused(
    docsgen: ModuleType, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(docsgen.GENERATORS, "demo-block", lambda: "| a |")
    assert docsgen.expand("x\n<!-- generated: demo-block -->\ny\n") == "x\n| a |\ny\n"
    with pytest.raises(docsgen.DocsError, match=r"guide\.md: unknown generated block 'nope'"):
        docsgen.expand("<!-- generated: nope -->\n", "guide.md")


def test_every_page_names_known_generated_blocks(docsgen: ModuleType) -> None:
    for page in DOCS.rglob("*.md"):
        for name in re.findall(r"^<!-- generated: ([a-z0-9-]+) -->$", page.read_text(), re.M):
            assert name in docsgen.GENERATORS, f"{page}: {name}"


def test_the_depth_stages_line_names_each_stage_and_its_budget(docsgen: ModuleType) -> None:
    stages = {
        "median_ms": {
            "frames": 0.03,
            "mount": 0.001,
            "obstacle": 0.06,
            "detector": 0.3,
            "law_lane": 0.08,
            "backup": 0.0,
            "row_end": 0.05,
            "shaping_telemetry": 0.01,
            "glue": 0.121,
        },
        "budget_ms": {"detector": 0.18, "obstacle": 0.05, "row_end": 0.05, "glue": 0.15},
    }
    text = docsgen._stages_text(stages)
    assert text.startswith("frame checks 0.030; mount estimate 0.001; obstacle 0.060 (over 0.05)")
    assert "detector 0.300 (over 0.18); law + lane 0.080; row end 0.050 (<= 0.05)" in text
    assert text.endswith("all but detector, obstacle, row end 0.121 (<= 0.15)")
    assert "backup" not in text  # the depth bench has no CNN fallback


def test_the_freeze_table_marks_the_held_out_choice(docsgen: ModuleType) -> None:
    def depth(val: float, proxy: float, mean: float, seconds: float) -> dict[str, Any]:
        recall = {"left": 0.9, "center": 1.0, "right": 0.8}
        return {
            "val_accuracy": val,
            "best_epoch": 3,
            "epochs": 4,
            "train_seconds": seconds,
            "trainable_parameters": 1234567,
            "held_out": {"proxy": {"n": 300, "accuracy": proxy, "recall": recall}},
            "held_out_mean_accuracy": mean,
        }

    results = {
        "held_out_families": ["proxy"],
        "depths": {"-1": depth(0.6, 0.7, 0.7, 90.0), "2": depth(0.8, 0.9, 0.9, 1200.0)},
        "choice": 2,
        "choice_by_val": 2,
    }
    table = docsgen.results_cnn_freeze({"cnn-freeze": record(results)})
    assert row_of(table, "whole trunk") == (
        "| whole trunk (`-1`) | 1,234,567 | 0.600 (epoch 3 of 4) | 0.700 (0.90/1.00/0.80) "
        "| 0.700 | 1.5 min |"
    )
    assert row_of(table, "stem + blocks 0-1") == (
        "| stem + blocks 0-1 (`2`) | 1,234,567 | 0.800 (epoch 3 of 4) | 0.900 (0.90/1.00/0.80) "
        "| **0.900** | 20.0 min |"
    )
    assert (
        "Chosen on the held-out families: `--freeze-blocks 2` (stem + blocks 0-1); the "
        "validation split would have chosen `2` (the same)."
    ) in table
    assert docsgen.results_cnn_freeze({}).startswith("*not measured yet*")


def test_the_field_table_before_after_and_control(docsgen: ModuleType) -> None:
    recall = {"left": 0.5, "center": 1.0, "right": 0.25}
    results = {
        "new_vineyard": "dormant",
        "test_frames": 300,
        "accuracy_before": 0.5833,
        "accuracy_after": 0.9,
        "recall_before": recall,
        "recall_after": recall,
        "old_accuracy_before": 0.95,
        "old_accuracy_after": 0.94,
        "accuracy_oracle": 0.91,
        "recall_oracle": recall,
        "auto_labels": 300,
        "auto_labels_by_class": {"left": 90, "center": 120, "right": 90},
        "wrong_auto_label_share": 0.04,
        "truth_boundary_deg": 7.0,
    }
    table = docsgen.results_cnn_field({"cnn-field": record(results)})
    assert row_of(table, "before") == (
        "| before (never saw dormant) | 0.583 (0.50/1.00/0.25) | 0.950 |"
    )
    assert row_of(table, "fine-tuned") == (
        "| fine-tuned on the robot's labels | **0.900** (0.50/1.00/0.25) | 0.940 |"
    )
    assert row_of(table, "control") == (
        "| control: the same frames, true labels | 0.910 (0.50/1.00/0.25) | - |"
    )
    assert "labelled 300 frames (left/center/right 90/120/90); 4.0 % disagree" in table
    del results["accuracy_oracle"], results["old_accuracy_before"]
    table = docsgen.results_cnn_field({"cnn-field": record(results)})
    assert "control" not in table and row_of(table, "before").endswith("| - |")
