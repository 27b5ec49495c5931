"""Experiments built from the other packages: field learning in the simulator, the freeze-depth
sweep judged on held-out families."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vinenav._lazy import attach

if TYPE_CHECKING:
    from vinenav.experiments.field_learning import CollectReport, PerturbConfig, collect
    from vinenav.experiments.field_report import summarise

__all__ = [
    "CollectReport",
    "PerturbConfig",
    "collect",
    "summarise",
]

__getattr__, __dir__ = attach(
    __name__,
    {
        "CollectReport": "vinenav.experiments.field_learning",
        "PerturbConfig": "vinenav.experiments.field_learning",
        "collect": "vinenav.experiments.field_learning",
        "summarise": "vinenav.experiments.field_report",
    },
)
