"""The frame every source yields, and opening a source by kind."""

from __future__ import annotations

import pytest

from vinenav.io.sources import Frame


def test_a_frame_with_an_error_is_not_ok() -> None:
    assert not Frame(1.0, None, None, error="bad").ok


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ([], "no source given (one of realsense, bag, sim)"),
        (["webcam"], "source 'webcam' is not one of realsense, bag, sim"),
        (["bag"], "a bag source needs exactly one FILE (a RealSense recording or a bag)"),
        (["sim", "x.bag"], "a sim source takes no file (got x.bag)"),
    ],
)
def test_open_source_refuses_what_it_cannot_open(spec: list[str], message: str) -> None:
    from vinenav.errors import SourceError
    from vinenav.io.opening import open_source

    with pytest.raises(SourceError) as info:
        open_source(spec)
    assert str(info.value) == message
