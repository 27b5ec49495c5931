"""The soak benchmark on a short run: every fault kind injected, each stopped with its reason in
the time the contract gives, commands within limits, the record complete."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from vinenav.bench.soak import FAULTS, SoakConfig, soak
from vinenav.cli.main import main

#: the shipped node parameters: ros.watchdog_timeout_s, ros.watchdog_period_s,
#: planner.max_frozen_s
TIMEOUT_S, PERIOD_S, MAX_FROZEN_S = 0.5, 0.1, 0.5
#: 8 Hz: frame times are exact binary fractions (n x 0.125 s), so no expected time sits on
#: a rounding edge
RATE_HZ = 8.0
DT = 1.0 / RATE_HZ


@pytest.fixture(scope="module")
def record() -> dict[str, Any]:
    cfg = SoakConfig(
        duration_s=26.0, rate_hz=RATE_HZ, width=160, height=120, fault_every_s=3.0, scenes=4
    )
    return soak(cfg)


def first_check_after(t: float) -> float:
    """The watchdog's first check strictly after ``t`` (checks at 0.05 + k x 0.1 s)."""
    k = math.floor((t - PERIOD_S / 2) / PERIOD_S + 1e-9) + 1
    return PERIOD_S / 2 + k * PERIOD_S


def test_every_fault_kind_is_injected_once_and_stopped(record: dict[str, Any]) -> None:
    log = record["fault_log"]
    assert [f["kind"] for f in log] == list(FAULTS)
    assert record["all_faults_stopped"] is True
    for kind in FAULTS:
        assert record["faults"][kind]["injected"] == record["faults"][kind]["stopped"] == 1
        assert record["faults"][kind]["drove_again"] == 1  # and drove again afterwards


@pytest.mark.parametrize(
    "kind", ["out_of_order", "wrong_encoding", "model_removed", "model_corrupted"]
)
def test_one_message_faults_stop_on_their_own_frame(record: dict[str, Any], kind: str) -> None:
    (fault,) = [f for f in record["fault_log"] if f["kind"] == kind]
    assert (fault["frames_to_stop"], fault["seconds_to_stop"]) == (1, 0.0)
    assert fault["drove_before_stop"] == 0


@pytest.mark.parametrize("kind", ["camera_stop", "colour_burst"])
def test_stream_faults_stop_within_the_watchdog_period(record: dict[str, Any], kind: str) -> None:
    (fault,) = [f for f in record["fault_log"] if f["kind"] == kind]
    onset = fault["onset_s"]
    # the last frame (of colour, or of both) came one frame before the onset; the first check
    # that finds it more than the timeout old stops the robot
    stop = first_check_after(onset - DT + TIMEOUT_S)
    assert fault["seconds_to_stop"] == pytest.approx(stop - onset)
    assert fault["seconds_to_stop"] <= TIMEOUT_S - DT + PERIOD_S + 1e-9
    assert fault["frames_to_stop"] == math.ceil((stop - onset) / DT - 1e-9)
    assert fault["reason"].startswith(
        "watchdog: newest color frame is" if kind == "colour_burst" else "watchdog: newest "
    )
    assert fault["drove_before_stop"] == 0


def test_a_frozen_camera_stops_one_frame_after_max_frozen_s(record: dict[str, Any]) -> None:
    (fault,) = [f for f in record["fault_log"] if f["kind"] == "frozen"]
    # the same picture from the onset on: 0.5 s (4 frames) is not yet more than the bound,
    # 0.625 s (the 5th) is
    assert (fault["frames_to_stop"], fault["seconds_to_stop"]) == (5, 0.625)
    assert fault["drove_before_stop"] == 5  # the frames up to 0.5 s drive, as they should
    assert fault["reason"] == "frozen camera: the same frame for 0.62 s (planner.max_frozen_s 0.5)"


def test_commands_latency_and_memory_are_reported(record: dict[str, Any]) -> None:
    limits = record["commands_within_limits"]
    assert limits["ok"] is True and limits["nonfinite"] == 0
    assert record["frames"] == 26 * 8
    lat = record["latency_ms"]
    assert 0 < lat["p50"] <= lat["p95"] <= lat["p99"] <= lat["max"]
    assert sum(record["latency_histogram"]["counts"]) == lat["n"]
    samples = record["rss_mb"]["samples"]
    assert [s[0] for s in samples[:3]] == [0.0, 1.0, 2.0]  # one a simulated second (at least)
    assert all(s[2] > 0 for s in samples)


def test_the_command_refuses_bad_numbers_and_keeps_an_earlier_record(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "soak", "--duration-s", "0"]) == 1
    assert capsys.readouterr().err == "ERROR: --duration-s 0.0 must be > 0 and finite\n"
    out = tmp_path / "soak.json"
    out.write_text("mine")
    assert main(["bench", "soak", "--duration-s", "5", "--json", str(out)]) == 1
    assert capsys.readouterr().err == f"ERROR: {out} exists; pass --overwrite to replace it\n"
    assert out.read_text() == "mine"


def test_a_short_run_through_the_command(tmp_path: Path) -> None:
    out = tmp_path / "soak.json"
    argv = ["bench", "soak", "--duration-s", "6", "--size", "160x120", "--json", str(out)]
    assert main([*argv, "--fault-every-s", "2", "--plot", str(tmp_path)]) == 0
    record = json.loads(out.read_text())
    assert [f["kind"] for f in record["fault_log"]] == ["camera_stop"]  # 2 s; none after 3 s
    assert (tmp_path / "soak_rss.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "soak_latency.png").read_bytes()[:4] == b"\x89PNG"
