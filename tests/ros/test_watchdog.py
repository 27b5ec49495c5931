from __future__ import annotations

import pytest

from vinenav.ros.watchdog import Watchdog


def fed(now: float) -> Watchdog:
    w = Watchdog(0.5, started_s=0.0)
    w.feed("depth", now)
    w.feed("color", now)
    w.paired(now)
    return w


def test_quiet_while_starting_up() -> None:
    w = Watchdog(0.5, started_s=10.0)
    assert w.check(10.4) is None
    assert w.expired is False


def test_nothing_received_after_the_timeout() -> None:
    w = Watchdog(0.5, started_s=10.0)
    assert w.check(10.75) == "watchdog: no depth frame received in 0.75 s (timeout 0.50 s)"
    assert w.expired is True


def test_fresh_frames() -> None:
    w = fed(1.0)
    assert w.check(1.5) is None  # exactly at the timeout is still fresh


def test_stale_depth_named() -> None:
    w = fed(1.0)
    w.feed("color", 1.6)
    assert w.check(1.7) == "watchdog: newest depth frame is 0.70 s old (timeout 0.50 s)"


def test_stale_color_named() -> None:
    w = fed(1.0)
    w.feed("depth", 1.6)
    assert w.check(1.7) == "watchdog: newest color frame is 0.70 s old (timeout 0.50 s)"


def test_streams_that_never_pair() -> None:
    w = fed(1.0)
    w.feed("depth", 2.0)
    w.feed("color", 2.0)
    reason = w.check(2.1)
    assert reason is not None
    assert reason.startswith("watchdog: no depth/color pair for 1.10 s (timeout 0.50 s)")


def test_recovers_when_fed() -> None:
    w = fed(1.0)
    assert w.check(2.0) is not None
    w.feed("depth", 2.0)
    w.feed("color", 2.0)
    w.paired(2.0)
    assert w.check(2.1) is None and w.expired is False


def test_errors() -> None:
    with pytest.raises(ValueError, match=r"timeout_s must be positive, got -1"):
        Watchdog(-1, started_s=0.0)
    with pytest.raises(ValueError, match=r"unknown stream 'ir' \(depth or color\)"):
        Watchdog(1.0, started_s=0.0).feed("ir", 0.0)
