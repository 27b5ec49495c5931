from __future__ import annotations

import numpy as np
import pytest

from vinenav.ros.pairing import Frame, FramePairer, PairingError

IMG = np.zeros((2, 2), np.uint16)


def d(t: float) -> Frame:
    return Frame("depth", t, IMG)


def c(t: float) -> Frame:
    return Frame("colour", t, IMG)


def test_pairs_equal_stamps_either_order() -> None:
    p = FramePairer(0.02)
    assert p.push(d(1.0)) is None
    pair = p.push(c(1.0))
    assert pair is not None
    assert (pair.depth.stamp_s, pair.colour.stamp_s, pair.stamp_s) == (1.0, 1.0, 1.0)
    assert p.push(c(2.0)) is None
    pair = p.push(d(2.0))
    assert pair is not None and pair.stamp_s == 2.0


def test_nearest_within_slop_wins() -> None:
    p = FramePairer(0.02)
    p.push(c(0.970))
    p.push(c(0.995))
    pair = p.push(d(1.0))
    assert pair is not None and pair.colour.stamp_s == 0.995


def test_outside_slop_waits() -> None:
    p = FramePairer(0.02)
    assert p.push(d(1.0)) is None
    assert p.push(c(1.03)) is None  # 30 ms apart: no pair
    pair = p.push(d(1.04))  # 10 ms from the buffered colour frame
    assert pair is not None and (pair.depth.stamp_s, pair.colour.stamp_s) == (1.04, 1.03)


def test_consumed_frames_do_not_pair_twice() -> None:
    p = FramePairer(0.05)
    p.push(d(1.0))
    assert p.push(c(1.0)) is not None
    # a second colour frame 10 ms later must not reuse the depth frame already paired
    assert p.push(c(1.01)) is None


def test_out_of_order_is_refused_then_stream_restarts() -> None:
    p = FramePairer(0.02)
    p.push(d(2.0))
    with pytest.raises(
        PairingError,
        match=r"depth frame out of order: stamp 1.500000 s is not after the previous 2.000000 s",
    ):
        p.push(d(1.5))
    assert p.last_stamp("depth") == 1.5
    # after the fault, the stream goes on from the new stamp
    assert p.push(d(1.6)) is None
    assert p.push(c(1.6)) is not None


def test_duplicate_stamp_is_out_of_order() -> None:
    p = FramePairer(0.02)
    p.push(c(3.0))
    with pytest.raises(PairingError, match=r"colour frame out of order: stamp 3.000000 s"):
        p.push(c(3.0))


def test_buffer_keeps_only_the_newest() -> None:
    p = FramePairer(0.001, buffer=2)
    for t in (1.0, 2.0, 3.0):
        p.push(d(t))
    assert p.push(c(1.0)) is None  # the 1.0 depth frame fell out of the buffer
    pair = p.push(c(3.0))
    assert pair is not None and pair.depth.stamp_s == 3.0


def test_reset_and_bad_slop() -> None:
    p = FramePairer(0.02)
    p.push(d(5.0))
    p.reset()
    assert p.last_stamp("depth") is None
    assert p.push(c(5.0)) is None
    with pytest.raises(ValueError, match=r"slop_s must be positive, got 0"):
        FramePairer(0)
