"""Pairing depth and colour by timestamp."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.io.sources import Frame, TimestampPairer


def run(
    events: list[tuple[str, float]], tol: float = 0.01
) -> tuple[list[tuple[float, object, object]], TimestampPairer]:
    p = TimestampPairer(tol)
    out = []
    for kind, t in events:
        out += p.push(kind, t, f"{kind[0]}{t:g}")
    p.flush()
    return out, p


def test_equal_stamps_pair_one_to_one() -> None:
    out, p = run([("depth", 1.0), ("color", 1.0), ("color", 2.0), ("depth", 2.0)])
    assert out == [(1.0, "d1", "c1"), (2.0, "d2", "c2")]
    assert (p.stats.pairs, p.stats.unpaired_depth, p.stats.unpaired_color) == (2, 0, 0)


def test_frames_beyond_the_tolerance_are_dropped_and_counted() -> None:
    # colour 1.05 is 50 ms from depth 1.0 (tolerance 10 ms): neither pairs; 2.0 and 2.005 do.
    out, p = run([("depth", 1.0), ("color", 1.05), ("depth", 2.0), ("color", 2.005)])
    assert out == [(2.0, "d2", "c2.005")]
    assert (p.stats.unpaired_depth, p.stats.unpaired_color) == (1, 1)


def test_the_nearer_of_two_colour_frames_is_chosen() -> None:
    # Both colour frames are within 10 ms of depth 1.0; 1.001 is nearer than 0.995.
    out, p = run([("color", 0.995), ("color", 1.001), ("depth", 1.0)])
    assert out == [(1.0, "d1", "c1.001")]
    assert p.stats.unpaired_color == 1


def test_out_of_order_frames_are_dropped() -> None:
    out, p = run([("depth", 2.0), ("depth", 1.0), ("color", 2.0)])
    assert out == [(2.0, "d2", "c2")]
    assert p.stats.out_of_order == 1


def test_unfinished_frames_count_as_unpaired_at_the_end() -> None:
    out, p = run([("depth", 1.0), ("depth", 1.5)])
    assert out == []
    assert p.stats.unpaired_depth == 2


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match=r"pairing tolerance -1 s must be >= 0"):
        TimestampPairer(-1)
    with pytest.raises(ValueError, match=r"stream kind 'ir' is not 'depth' or 'color'"):
        TimestampPairer().push("ir", 0.0, None)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(0, 10_000), min_size=1, max_size=20, unique=True))
def test_swapping_depth_and_colour_roles_pairs_the_same_stamps(ms: list[int]) -> None:
    stamps = sorted(m / 100.0 for m in ms)  # >= 10 ms apart: every depth has one partner
    events = [e for t in stamps for e in (("depth", t), ("color", t + 0.002))]
    swapped = [("color" if k == "depth" else "depth", t) for k, t in events]
    a, _ = run(events, tol=0.003)
    b, _ = run(swapped, tol=0.003)
    assert len(a) == len(b) == len(stamps)
    assert sorted(round(t, 6) for t, _, _ in a) == [round(t, 6) for t in stamps]


def test_a_frame_with_an_error_is_not_ok() -> None:
    assert not Frame(1.0, None, None, error="bad").ok


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ([], "no source given (one of realsense, bag, sim)"),
        (["webcam"], "--source 'webcam' is not one of realsense, bag, sim"),
        (["bag"], "--source bag needs exactly one FILE (a RealSense recording or a bag)"),
        (["sim", "x.bag"], "--source sim takes no file (got x.bag)"),
    ],
)
def test_open_source_refuses_what_it_cannot_open(spec: list[str], message: str) -> None:
    from vinenav.io.sources import SourceError, open_source

    with pytest.raises(SourceError) as info:
        open_source(spec)
    assert str(info.value) == message
