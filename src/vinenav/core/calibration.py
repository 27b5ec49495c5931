"""What a recording says about the camera mount and the detector thresholds (calibrate).

Per depth frame:

* **mount**: the ground-plane fit of :func:`vinenav.core.ground.fit_ground` (gated by the
  configured mount as in the planner); over the frames, the median and the spread (the
  interquartile range) of height, pitch and roll.
* **thresholds**, on the frames where the configured detector finds a window: with m the
  frame's robust maximum depth (``detector.max_percentile`` of its valid readings), the row
  end's near edge is the 10th percentile of the window's depths over m, and the canopy
  around it the median over m of a band ``band_px`` wide around the window. A ``far_ratio``
  between the two separates row end from canopy: the candidate is the midpoint of their
  medians over the frames. The detector calls a far region a hole when more than a quarter
  of its border lies nearer than ``min_border_ratio`` x the threshold, so the candidate
  ``min_border_ratio`` is 0.9 x the 5th percentile over the frames of the band's lower
  quartile over the candidate threshold: at most one row end in twenty would come close.

These are candidates for a person to check (the report says how far apart row end and canopy
were); nothing here changes the planner.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vinenav.core.camera import CameraMount, Intrinsics, MountEstimateConfig
from vinenav.core.detector import detect_window
from vinenav.core.ground import GroundFit, fit_ground
from vinenav.core.settings import DetectorConfig

#: The band around a window taken as its surroundings (pixels at 640 wide, scaled).
BAND_PX = 16


@dataclass
class Calibration:
    """Accumulates frames; :meth:`summary` gives the report and :meth:`yaml_values` the keys."""

    prior: CameraMount
    estimate: MountEstimateConfig
    detector: DetectorConfig
    max_depth_mm: int
    fits: list[GroundFit] = field(default_factory=list)
    refused: dict[str, int] = field(default_factory=dict)
    row_end: list[float] = field(default_factory=list)  # per frame: window P10 / max
    canopy: list[float] = field(default_factory=list)  # per frame: band median / max
    band_low: list[float] = field(default_factory=list)  # per frame: band P25 / max
    frames: int = 0
    windows: int = 0

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng(0)

    def add(self, depth_mm: np.ndarray, intr: Intrinsics) -> None:
        """One uint16 mm depth frame with its intrinsics (scaled to its size)."""
        self.frames += 1
        fit = fit_ground(depth_mm, intr, self.prior, self.estimate, self._rng)
        if isinstance(fit, str):
            key = "".join("#" if c.isdigit() else c for c in fit)  # counts by kind of refusal
            self.refused[key] = self.refused.get(key, 0) + 1
        else:
            self.fits.append(fit)
        det = detect_window(depth_mm, self.detector, self.max_depth_mm)
        if det.window is None:
            return
        valid = (depth_mm > 0) & (depth_mm <= self.max_depth_mm)
        values = depth_mm[valid]
        if values.size == 0:
            return
        top = float(np.percentile(values, self.detector.max_percentile))
        w = det.window
        inside = depth_mm[w.y : w.y + w.h, w.x : w.x + w.w]
        inside = inside[(inside > 0) & (inside <= self.max_depth_mm)]
        band = max(1, int(round(BAND_PX * depth_mm.shape[1] / 640)))
        y0, x0 = max(0, w.y - band), max(0, w.x - band)
        around = np.zeros(depth_mm.shape, bool)
        around[y0 : w.y + w.h + band, x0 : w.x + w.w + band] = True
        around[w.y : w.y + w.h, w.x : w.x + w.w] = False
        ring = depth_mm[around & valid]
        if inside.size == 0 or ring.size == 0 or top <= 0:
            return
        self.windows += 1
        self.row_end.append(float(np.percentile(inside, 10)) / top)
        self.canopy.append(float(np.median(ring)) / top)
        self.band_low.append(float(np.percentile(ring, 25)) / top)

    def mount(self) -> dict[str, dict[str, float]] | None:
        """Median and interquartile range of height, pitch and roll (None: no fits)."""
        if not self.fits:
            return None
        out = {}
        for name in ("height_m", "pitch_deg", "roll_deg"):
            v = np.array([getattr(f, name) for f in self.fits])
            q1, med, q3 = np.percentile(v, [25, 50, 75])
            out[name] = {
                "median": float(med),
                "iqr": float(q3 - q1),
                "min": float(v.min()),
                "max": float(v.max()),
            }
        return out

    def thresholds(self) -> dict[str, float] | None:
        """The candidate ``far_ratio`` and ``min_border_ratio`` (None: no windows)."""
        if not self.row_end:
            return None
        row_end, canopy = float(np.median(self.row_end)), float(np.median(self.canopy))
        far_ratio = min(max((row_end + canopy) / 2.0, 0.05), 0.95)
        low = np.array(self.band_low) / far_ratio
        border = min(max(0.9 * float(np.percentile(low, 5)), 0.0), 1.0)
        return {
            "far_ratio": round(far_ratio, 3),
            "min_border_ratio": round(border, 3),
            "row_end_ratio_median": row_end,
            "canopy_ratio_median": canopy,
            "separation": row_end - canopy,
        }

    def summary(self) -> dict[str, object]:
        return {
            "frames": self.frames,
            "ground_fits": len(self.fits),
            "ground_refused": dict(sorted(self.refused.items())),
            "mount": self.mount(),
            "windows": self.windows,
            "thresholds": self.thresholds(),
        }

    def yaml_values(self) -> dict[str, dict[str, object]]:
        """The configuration keys the report supports (only those it has evidence for)."""
        out: dict[str, dict[str, object]] = {}
        mount = self.mount()
        if mount is not None:
            out["camera"] = {
                "mount": {
                    k: round(v["median"], 3 if k == "height_m" else 2) for k, v in mount.items()
                }
            }
        thresholds = self.thresholds()
        if thresholds is not None:
            out["detector"] = {
                "far_ratio": thresholds["far_ratio"],
                "min_border_ratio": thresholds["min_border_ratio"],
            }
        return out
