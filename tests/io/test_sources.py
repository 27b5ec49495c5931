"""The frame every source yields."""

from __future__ import annotations

from vinenav.io.sources import Frame


def test_a_frame_with_an_error_is_not_ok() -> None:
    assert not Frame(1.0, None, None, error="bad").ok
