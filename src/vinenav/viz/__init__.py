"""Debug pictures: depth colouring and the window/command overlay."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vinenav._lazy import attach

if TYPE_CHECKING:
    from vinenav.viz.overlay import colorize_depth, draw_overlay, write_rgb

__all__ = [
    "colorize_depth",
    "draw_overlay",
    "write_rgb",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        "colorize_depth": "vinenav.viz.overlay",
        "draw_overlay": "vinenav.viz.overlay",
        "write_rgb": "vinenav.viz.overlay",
    },
)
