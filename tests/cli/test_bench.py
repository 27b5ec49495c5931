"""``vinenav bench``: sections to JSON and a table; skipped and failing sections; the
middleware benchmark's arguments."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from vinenav import bench
from vinenav.cli import main as cli
from vinenav.cli.bench import table_rows


def test_depth_section_quick(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "runs" / "bench.json"
    assert cli.main(["bench", "--only", "depth", "--quick", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    depth = data["sections"]["depth"]
    assert (depth["threads"], depth["downsample"], depth["accuracy"]["frames"]) == (1, 4, 6)
    assert set(data["machine"]) >= {"machine", "cpus", "python", "opencv"}
    # The table shows every scalar of the record, under its dotted name, as written.
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "[depth]" and lines[-1] == f"wrote {out}"
    shown = [line.split()[0] for line in lines[1:-1]]
    assert shown == [key for key, _ in table_rows(depth)]
    assert "accuracy.in_lane_fraction" in shown and "without_lane_centring.median_ms" in shown


def test_a_skipped_section_passes(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def later(quick: bool) -> dict[str, Any]:
        import vinenav_not_written_yet  # type: ignore[import-not-found]  # noqa: F401

        return {}

    monkeypatch.setitem(bench.SECTIONS, "later", bench.Section("later", "-", later))
    assert cli.main(["bench", "--only", "later"]) == 0
    assert capsys.readouterr().out == (
        "[later]\n  skipped  needs vinenav_not_written_yet, which is not installed\n"
    )


def test_failing_section_is_reported(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def broken(quick: bool) -> dict[str, Any]:
        raise TypeError("no frames")

    monkeypatch.setitem(bench.SECTIONS, "broken", bench.Section("broken", "-", broken))
    assert cli.main(["bench", "--only", "broken"]) == 1
    captured = capsys.readouterr()
    assert captured.out == "[broken]\n  error  TypeError: no frames\n"
    assert captured.err.endswith("ERROR: some bench sections failed (see 'error' above)\n")


def test_unknown_section(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["bench", "--only", "depth,gpu"]) == 1
    assert capsys.readouterr().err == (
        "ERROR: unknown bench section 'gpu' "
        "(known: depth, render, cnn, pipeline, geometry, soak, cue)\n"
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--frames", "0"], "frames must be >= 1, got 0"),
        (["--rate", "0"], "rate must be > 0 Hz, got 0"),
        (["--size", "640"], "size must be WIDTHxHEIGHT, e.g. 640x480, got '640'"),
        (["--fastdds-profile", "nope.xml"], "nope.xml: no such file"),
    ],
)
def test_middleware_arguments_are_checked_before_anything_starts(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mw" / "bench.json"
    assert cli.main(["bench", "middleware", *args, "--out", str(out)]) == 1
    assert capsys.readouterr().err == f"ERROR: {message}\n"
    assert not out.parent.exists()


def test_middleware_ros2_needs_a_local_discovery_range(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    out = tmp_path / "bench.json"
    args = ["bench", "middleware", "--frames", "1", "--size", "32x24", "--out", str(out)]
    assert cli.main(args) == 1
    err = capsys.readouterr().err
    assert err.startswith("ERROR: ") and err.count("\n") == 1
    assert err.endswith("set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and run inside `unshare -n`\n")
    assert not out.exists()
