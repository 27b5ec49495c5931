"""The one depth/colour pairer (ROS nodes, bags, RealSense playback)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.io.pairing import OutOfOrder, Pairer, Stream
from vinenav.io.sources import Frame


def img(stamp_s: float) -> np.ndarray:
    """A 1x1 image that carries its own stamp (in ms), so a pair shows which frames it took."""
    return np.full((1, 1), round(stamp_s * 1000), np.uint32)


def ms(a: np.ndarray | None) -> int:
    assert a is not None
    return int(a[0, 0])


def run(
    events: list[tuple[Stream, float]], slop: float = 0.01, policy: OutOfOrder = "fault"
) -> tuple[list[Frame], Pairer]:
    p = Pairer(slop, on_out_of_order=policy)
    out = [f for s, t in events if (f := p.push(s, t, img(t))) is not None]
    p.flush()
    return out, p


def pairs(frames: list[Frame]) -> list[tuple[float, int, int]]:
    return [(f.stamp_s, ms(f.depth), ms(f.rgb)) for f in frames]


def test_equal_stamps_pair_one_to_one_in_either_order() -> None:
    out, p = run([("depth", 1.0), ("color", 1.0), ("color", 2.0), ("depth", 2.0)])
    assert pairs(out) == [(1.0, 1000, 1000), (2.0, 2000, 2000)]
    assert (p.stats.pairs, p.stats.unpaired_depth, p.stats.unpaired_color) == (2, 0, 0)


def test_the_pair_carries_the_depth_frames_stamp() -> None:
    # the depth frame drives the control law, so its time is the command's
    out, _ = run([("depth", 1.004), ("color", 1.0)])
    assert pairs(out) == [(1.004, 1004, 1000)]


def test_the_nearest_buffered_frame_within_the_slop_wins() -> None:
    out, p = run([("color", 0.970), ("color", 0.995), ("depth", 1.0)], slop=0.02)
    assert pairs(out) == [(1.0, 1000, 995)]
    assert p.stats.unpaired_color == 1  # 0.970 can no longer pair


def test_a_pair_is_made_on_arrival_without_waiting_for_a_nearer_frame() -> None:
    # On the robot, waiting for colour 1.001 would cost a frame of latency.
    out, p = run([("color", 0.995), ("depth", 1.0), ("color", 1.001)])
    assert pairs(out) == [(1.0, 1000, 995)]
    assert p.stats.unpaired_color == 1


def test_frames_beyond_the_slop_wait_then_go_unpaired() -> None:
    # colour 1.05 is 50 ms from depth 1.0 (slop 10 ms): neither pairs; 2.0 and 2.005 do.
    out, p = run([("depth", 1.0), ("color", 1.05), ("depth", 2.0), ("color", 2.005)])
    assert pairs(out) == [(2.0, 2000, 2005)]
    assert (p.stats.unpaired_depth, p.stats.unpaired_color) == (1, 1)


def test_a_later_frame_pairs_with_a_buffered_one() -> None:
    out, _ = run([("depth", 1.0), ("color", 1.03), ("depth", 1.04)], slop=0.02)
    assert pairs(out) == [(1.04, 1040, 1030)]


def test_consumed_frames_do_not_pair_twice() -> None:
    out, _ = run([("depth", 1.0), ("color", 1.0), ("color", 1.01)], slop=0.05)
    assert len(out) == 1


def test_the_buffer_keeps_only_the_newest() -> None:
    p = Pairer(0.001, on_out_of_order="fault", buffer=2)
    for t in (1.0, 2.0, 3.0):
        assert p.push("depth", t, img(t)) is None
    assert p.stats.unpaired_depth == 1  # 1.0 fell out of the buffer
    assert p.push("color", 1.0, img(1.0)) is None
    pair = p.push("color", 3.0, img(3.0))
    assert pair is not None and ms(pair.depth) == 3000


def test_unfinished_frames_count_as_unpaired_at_the_end() -> None:
    out, p = run([("depth", 1.0), ("depth", 1.5)])
    assert out == []
    assert p.stats.unpaired_depth == 2


def test_out_of_order_fault_is_a_frame_with_the_reason_then_the_stream_restarts() -> None:
    p = Pairer(0.02, on_out_of_order="fault")
    assert p.push("depth", 2.0, img(2.0)) is None
    fault = p.push("depth", 1.5, img(1.5))
    assert fault is not None and not fault.ok
    assert (fault.stamp_s, fault.depth, fault.rgb) == (1.5, None, None)
    assert fault.error == (
        "depth frame out of order: stamp 1.500000 s is not after the previous 2.000000 s"
    )
    assert (p.stats.out_of_order, p.stats.unpaired_depth) == (1, 1)  # 2.0 was thrown away
    # after the fault, the stream goes on from the new stamp
    assert p.push("depth", 1.6, img(1.6)) is None
    pair = p.push("color", 1.6, img(1.6))
    assert pair is not None and pair.ok and pair.stamp_s == 1.6


def test_a_duplicate_stamp_is_out_of_order() -> None:
    p = Pairer(0.02, on_out_of_order="fault")
    p.push("color", 3.0, img(3.0))
    fault = p.push("color", 3.0, img(3.0))
    assert fault is not None
    assert fault.error == (
        "color frame out of order: stamp 3.000000 s is not after the previous 3.000000 s"
    )


def test_out_of_order_drop_discards_only_that_frame() -> None:
    out, p = run([("depth", 2.0), ("depth", 1.0), ("color", 2.0)], policy="drop")
    assert pairs(out) == [(2.0, 2000, 2000)]  # 2.0 stayed buffered
    assert p.stats.out_of_order == 1


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match=r"^pairing slop -1 s must be >= 0$"):
        Pairer(-1, on_out_of_order="fault")
    with pytest.raises(ValueError, match=r"^on_out_of_order 'skip' is not one of drop, fault$"):
        Pairer(0.02, on_out_of_order="skip")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^pairing buffer 0 must be >= 1$"):
        Pairer(0.02, on_out_of_order="fault", buffer=0)
    with pytest.raises(ValueError, match=r"^stream 'colour' is not 'depth' or 'color'$"):
        Pairer(0.02, on_out_of_order="fault").push("colour", 0.0, img(0.0))  # type: ignore[arg-type]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(0, 10_000), min_size=1, max_size=20, unique=True))
def test_swapping_depth_and_colour_roles_pairs_the_same_stamps(stamps_ms: list[int]) -> None:
    stamps = sorted(m / 100.0 for m in stamps_ms)  # >= 10 ms apart: every depth has one partner
    events: list[tuple[Stream, float]] = [
        e for t in stamps for e in (("depth", t), ("color", t + 0.002))
    ]
    swapped: list[tuple[Stream, float]] = [
        ("color" if k == "depth" else "depth", t) for k, t in events
    ]
    a, _ = run(events, slop=0.003)
    b, _ = run(swapped, slop=0.003)
    assert len(a) == len(b) == len(stamps)
    assert [round(f.stamp_s, 6) for f in a] == [round(t, 6) for t in stamps]
