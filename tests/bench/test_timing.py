"""The one timing helper: what it calls, and its statistics on known durations."""

from __future__ import annotations

import numpy as np
import pytest

from vinenav.bench.timing import Timing, measure, time_ms


def test_measure_calls_warmup_plus_repeats() -> None:
    calls: list[int] = []
    timing = measure(lambda: calls.append(1), repeats=7, warmup=3)
    assert len(calls) == 10
    assert timing.repeats == 7 and timing.wall_ms.shape == timing.cpu_ms.shape == (7,)


def test_time_ms_keeps_the_bench_record_fields() -> None:
    out = time_ms(lambda: None, repeats=4, warmup=0)
    assert set(out) == {"median_ms", "p99_ms", "mean_ms", "cpu_median_ms", "repeats"}
    assert out["repeats"] == 4


def test_statistics_of_known_durations() -> None:
    # 1, 2, 3, 4, 10 ms: median 3, mean 20 / 5 = 4; numpy's linear p99 lies 0.96 of the way
    # from 4 to 10 (rank 0.99 * 4 = 3.96): 4 + 0.96 * 6 = 9.76.
    t = Timing(np.array([2.0, 1.0, 10.0, 4.0, 3.0]), np.array([1.0, 1.0, 2.0, 2.0, 2.0]))
    assert (t.median_ms, t.mean_ms, t.max_ms, t.cpu_median_ms) == (3.0, 4.0, 10.0, 2.0)
    assert t.p99_ms == pytest.approx(9.76)
    assert t.percentile_ms(50) == 3.0
    assert t.fps == pytest.approx(1000 / 3)  # a typical call
    assert t.mean_fps == 250.0  # throughput: 5 calls in 20 ms


def test_durations_measured_elsewhere_are_seconds() -> None:
    t = Timing.of_seconds([0.010, 0.030, 0.020])
    assert (t.median_ms, t.max_ms, t.repeats) == pytest.approx((20.0, 30.0, 3))


def test_repeats_must_be_positive() -> None:
    with pytest.raises(ValueError, match="repeats must be >= 1, got 0"):
        measure(lambda: None, repeats=0)
