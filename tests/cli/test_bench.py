"""``vinenav bench``: sections to JSON and a table; missing sections are skipped."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vinenav.cli import bench
from vinenav.cli import main as cli


def test_depth_section_quick(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "runs" / "bench.json"
    assert cli.main(["bench", "--only", "depth", "--quick", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    depth = data["sections"]["depth"]
    assert depth["threads"] == 1 and depth["downsample"] == 4
    assert 0 < depth["median_ms"] <= depth["p99_ms"]
    assert depth["fps"] == pytest.approx(1000.0 / depth["median_ms"])
    assert depth["accuracy"]["frames"] == 6
    assert 0 <= depth["accuracy"]["in_lane"] <= depth["accuracy"]["found"] <= 6
    assert set(data["machine"]) >= {"machine", "cpus", "python", "opencv"}
    table = capsys.readouterr().out
    assert "[depth]" in table and "median_ms" in table and "accuracy.in_lane_fraction" in table


def test_missing_module_is_skipped(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(bench.SECTIONS, "later", "vinenav.not_written_yet:bench_later")
    assert cli.main(["bench", "--only", "later"]) == 0
    out = capsys.readouterr().out
    assert (
        "skipped  vinenav.not_written_yet unavailable (vinenav.not_written_yet not installed" in out
    )


def test_failing_section_is_reported(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # vinenav.bench.depth.paper_detector needs an argument: calling it bare raises TypeError.
    monkeypatch.setitem(bench.SECTIONS, "broken", "vinenav.bench.depth:paper_detector")
    assert cli.main(["bench", "--only", "broken"]) == 1
    captured = capsys.readouterr()
    assert "error  TypeError:" in captured.out
    assert captured.err.endswith("ERROR: some bench sections failed (see 'error' above)\n")


def test_unknown_section(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["bench", "--only", "depth,gpu"]) == 1
    err = capsys.readouterr().err
    # Later sections may join the list: only the first four are fixed.
    assert err.startswith("ERROR: unknown bench section 'gpu' (known: depth, render, cnn, pipeline")
    assert err.count("\n") == 1


def test_a_section_in_its_own_process_gives_the_same_record() -> None:
    section = bench.run_section_isolated("depth", quick=True)
    assert section["threads"] == 1 and section["downsample"] == 4
    assert section["accuracy"]["frames"] == 6
