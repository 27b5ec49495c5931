"""The section registry and its runner: selection, skips, errors, one interpreter each."""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

from vinenav import bench
from vinenav.bench.runner import run_section, run_section_isolated, run_sections, select
from vinenav.errors import UsageError

#: Fields of a record that are measured times (they differ from run to run).
TIMED = ("_ms", "fps")
#: Verdicts on timings (a budget or target met).
JUDGED = ("within_budget", "meets_target")


def deterministic(record: dict[str, Any]) -> dict[str, Any]:
    """``record`` without its timings, through JSON like a record from another process."""
    out: dict[str, Any] = {}
    for key, value in json.loads(json.dumps(record, default=str)).items():
        if key.endswith(TIMED) or key in JUDGED:
            continue  # a timing (or a table of them, as the stage breakdown) or its verdict
        out[key] = deterministic(value) if isinstance(value, dict) else value
    return out


def test_the_registry_lists_the_sections_in_order() -> None:
    assert list(bench.SECTIONS) == ["depth", "render", "cnn", "pipeline", "geometry", "soak", "cue"]
    assert all(s.name == name for name, s in bench.SECTIONS.items())


def test_a_name_registers_once(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(bench, "SECTIONS", dict(bench.SECTIONS))
    with pytest.raises(ValueError, match="bench section 'depth' is registered twice"):
        bench.section("depth", "again")(lambda quick: {})


def test_select_keeps_the_order_given_and_names_the_unknown() -> None:
    assert select(None) == ["depth", "render", "cnn", "pipeline", "geometry", "soak", "cue"]
    assert select(" pipeline,depth ") == ["pipeline", "depth"]
    with pytest.raises(UsageError) as exc:
        select("depth,gpu,tpu")
    assert str(exc.value) == (
        "unknown bench section 'gpu', 'tpu' "
        "(known: depth, render, cnn, pipeline, geometry, soak, cue)"
    )
    with pytest.raises(UsageError, match=r"^unknown bench section ',' \(known: "):
        select(",")


def test_a_section_without_its_package_is_skipped(monkeypatch: pytest.MonkeyPatch) -> None:
    def later(quick: bool) -> dict[str, Any]:
        import vinenav_not_written_yet  # type: ignore[import-not-found]  # noqa: F401

        return {}

    monkeypatch.setitem(bench.SECTIONS, "later", bench.Section("later", "-", later))
    assert run_section("later") == {
        "skipped": "needs vinenav_not_written_yet, which is not installed"
    }


def test_a_raising_section_is_recorded(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(quick: bool) -> dict[str, Any]:
        raise ZeroDivisionError("division by zero")

    monkeypatch.setitem(bench.SECTIONS, "broken", bench.Section("broken", "-", broken))
    assert run_section("broken") == {"error": "ZeroDivisionError: division by zero"}


def test_quick_reaches_the_section_and_records_arrive_in_order(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    seen: list[tuple[str, dict[str, Any]]] = []
    monkeypatch.setitem(
        bench.SECTIONS, "echo", bench.Section("echo", "-", lambda quick: {"quick": quick})
    )
    out = run_sections(["echo"], quick=True, on_record=lambda n, r: seen.append((n, r)))
    assert out["sections"] == {"echo": {"quick": True}} and seen == [("echo", {"quick": True})]
    assert set(out["machine"]) >= {"machine", "cpus", "python", "numpy", "opencv", "when"}


def test_a_section_in_its_own_process_gives_the_same_record() -> None:
    here = run_section("depth", quick=True)
    there = run_section_isolated("depth", quick=True)
    # Timings differ run to run; everything else (sizes, settings, the seeded accuracy counts)
    # is the same in the child's interpreter.
    assert deterministic(there) == deterministic(here)
    assert set(there) == set(here)  # and it has the same timing fields
    assert deterministic(here)["accuracy"]["frames"] == 6
    assert math.isfinite(there["median_ms"]) and there["median_ms"] > 0


def test_a_child_that_dies_is_an_error() -> None:
    # The child refuses a name it does not know (it was not registered in its interpreter).
    assert run_section_isolated("not-a-section") == {
        "error": "the section's process exited with code 2"
    }
