"""Image data sets: the layout and manifest, splits, frames from videos, the
auto-labeller and its writer, the one sharpness measure (:mod:`vinenav.datasets.sharpness`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vinenav._lazy import attach

if TYPE_CHECKING:
    from vinenav.datasets.autolabel import AutoLabelConfig, AutoLabeler
    from vinenav.datasets.layout import (
        Sample,
        append_manifest,
        domain_split,
        random_split,
        read_manifest,
        write_manifest,
    )
    from vinenav.datasets.splits import share_domain_split
    from vinenav.datasets.video import frames_from_video
    from vinenav.datasets.writer import AutoLabelWriter
    from vinenav.errors import DatasetError

__all__ = [
    "AutoLabelConfig",
    "AutoLabelWriter",
    "AutoLabeler",
    "DatasetError",
    "Sample",
    "append_manifest",
    "domain_split",
    "frames_from_video",
    "random_split",
    "read_manifest",
    "share_domain_split",
    "write_manifest",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        "Sample": "vinenav.datasets.layout",
        "append_manifest": "vinenav.datasets.layout",
        "domain_split": "vinenav.datasets.layout",
        "random_split": "vinenav.datasets.layout",
        "read_manifest": "vinenav.datasets.layout",
        "write_manifest": "vinenav.datasets.layout",
        "share_domain_split": "vinenav.datasets.splits",
        "frames_from_video": "vinenav.datasets.video",
        "AutoLabelConfig": "vinenav.datasets.autolabel",
        "AutoLabeler": "vinenav.datasets.autolabel",
        "AutoLabelWriter": "vinenav.datasets.writer",
        "DatasetError": "vinenav.errors",
    },
)
