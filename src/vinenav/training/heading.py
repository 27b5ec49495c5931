"""The heading output as fine yaw bins: one classifier that gives the paper's three classes
and the row's bearing.

The network classifies the camera's yaw relative to the row into ``K`` equal bins over
[-max_deg, max_deg], ordered from the most left-turned camera (yaw +max, the "left" class)
to the most right-turned, so mirroring a frame reverses the bin order exactly as it swaps
left and right. The export wraps it (:class:`ClassesAndBearing`): the three class logits are
the log-sum-exp of their bins (centre: |yaw| below the class boundary), the bearing the
probability-weighted mean of the bins' bearings (REP 103: bearing = -yaw, > 0 when the row
runs left of the optical axis). Training needs nothing new: cross-entropy on the bin index.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn

from vinenav.core.types import LABELS
from vinenav.errors import ConfigError

BEARING_OUTPUT = "row_bearing_rad"


@dataclass(frozen=True)
class HeadingBins:
    """``max_deg`` / ``bin_deg`` bins each side; the class boundary a multiple of a bin."""

    max_deg: float = 60.0
    bin_deg: float = 10.0
    boundary_deg: float = 10.0

    def __post_init__(self) -> None:
        n = 2.0 * self.max_deg / self.bin_deg
        b = self.boundary_deg / self.bin_deg
        if not (self.bin_deg > 0 and self.max_deg > 0 and abs(n - round(n)) < 1e-9):
            raise ConfigError(
                f"heading bins: 2 x max_deg ({self.max_deg}) must be a multiple of bin_deg "
                f"({self.bin_deg})"
            )
        if not (abs(b - round(b)) < 1e-9 and 0 < self.boundary_deg < self.max_deg):
            raise ConfigError(
                f"heading bins: the class boundary ({self.boundary_deg} deg) must be a multiple "
                f"of bin_deg ({self.bin_deg}) between 0 and max_deg ({self.max_deg})"
            )

    @classmethod
    def from_training(cls, training: Mapping[str, Any]) -> HeadingBins:
        return cls(
            float(training.get("heading_max_deg", 60.0)),
            float(training.get("heading_bin_deg", 10.0)),
            float(training.get("class_boundary_deg", 10.0)),
        )

    @property
    def n(self) -> int:
        return round(2.0 * self.max_deg / self.bin_deg)

    def index(self, yaw_deg: float) -> int:
        """The bin of a camera yaw (deg, REP 103: > 0 turned left); beyond +-max the end bins."""
        k = math.floor((self.max_deg - float(yaw_deg)) / self.bin_deg)
        return min(max(k, 0), self.n - 1)

    def yaw_deg(self, k: int) -> float:
        """Bin ``k``'s centre yaw."""
        return self.max_deg - self.bin_deg * (k + 0.5)

    def label(self, k: int) -> str:
        """The class of bin ``k``."""
        yaw = self.yaw_deg(k)
        if abs(yaw) < self.boundary_deg:
            return "center"
        return "left" if yaw > 0 else "right"

    def names(self) -> list[str]:
        """Bin labels for a checkpoint: ``yaw+55`` ... ``yaw-55``."""
        return [f"yaw{self.yaw_deg(k):+g}" for k in range(self.n)]

    def groups(self) -> list[list[int]]:
        """Bin indices of each class in LABELS order."""
        return [[k for k in range(self.n) if self.label(k) == c] for c in LABELS]


class ClassesAndBearing(nn.Module):
    """A bin classifier -> (N x 3 class logits, N x 1 row bearing in rad)."""

    bearings: torch.Tensor

    def __init__(self, model: nn.Module, bins: HeadingBins) -> None:
        super().__init__()
        self.model = model
        self.groups = bins.groups()
        bearings = [-math.radians(bins.yaw_deg(k)) for k in range(bins.n)]
        self.register_buffer("bearings", torch.tensor(bearings, dtype=torch.float32))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        z = self.model(x)
        logits = torch.stack([torch.logsumexp(z[:, g], dim=1) for g in self.groups], dim=1)
        p = torch.softmax(z, dim=1)
        bearing = (p * self.bearings).sum(dim=1, keepdim=True)
        return logits, bearing
