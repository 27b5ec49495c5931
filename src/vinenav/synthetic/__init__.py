"""Synthetic scenes and sample frames (numpy only)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vinenav._lazy import attach

if TYPE_CHECKING:
    from vinenav.synthetic.samples import write_samples
    from vinenav.synthetic.scenes import RowScene, corridor_frame, render

__all__ = [
    "RowScene",
    "corridor_frame",
    "render",
    "write_samples",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        "RowScene": "vinenav.synthetic.scenes",
        "corridor_frame": "vinenav.synthetic.scenes",
        "render": "vinenav.synthetic.scenes",
        "write_samples": "vinenav.synthetic.samples",
    },
)
