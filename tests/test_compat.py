"""vinenav._compat.StrEnum behaves as 3.11's enum.StrEnum on every supported Python."""

from __future__ import annotations

from vinenav._compat import StrEnum


class Colour(StrEnum):
    RED = "red"
    DARK_BLUE = "dark blue"


def test_members_are_their_text() -> None:
    assert Colour.RED == "red" and isinstance(Colour.RED, str)
    assert str(Colour.DARK_BLUE) == "dark blue"
    assert f"{Colour.RED}|{Colour.RED:>5}" == "red|  red"
    assert Colour("dark blue") is Colour.DARK_BLUE
    assert "-".join([Colour.RED, Colour.DARK_BLUE]) == "red-dark blue"
