"""Value types shared by every layer: what the planner sees and what it says.

Sign convention (ROS REP 103): linear > 0 drives forward, angular > 0 turns left.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from vinenav._compat import StrEnum

#: Class order of every classifier output in vinenav. "left" means the camera
#: points at the left side of the row (so the robot must turn right).
LABELS: tuple[str, str, str] = ("left", "center", "right")


class Source(StrEnum):
    """Which part of the planner produced a command."""

    DEPTH = "depth"
    CNN = "cnn"
    OBSTACLE = "obstacle"
    STOP = "stop"
    #: Whole-block driving's headland manoeuvre, driven on wheel odometry.
    ODOMETRY = "odometry"


@dataclass(frozen=True)
class Window:
    """The far-field window at the end of the row, in pixels of the depth frame.

    ``d_px = Xw - Xc``: positive when the window lies right of the image centre.
    """

    x: int
    y: int
    w: int
    h: int
    area: int
    d_px: float

    @property
    def center_x(self) -> float:
        return self.x + self.w / 2.0

    def as_dict(self) -> dict[str, int]:
        return {"x": self.x, "y": self.y, "w": self.w, "h": self.h, "area": self.area}


@dataclass(frozen=True)
class Detection:
    """Outcome of the depth-window detector: a window, or none and why."""

    window: Window | None
    reason: str

    @property
    def found(self) -> bool:
        return self.window is not None


@dataclass(frozen=True)
class MountState:
    """The camera mount the planner used for a frame (:mod:`vinenav.core.ground`).

    ``estimated`` is False while the configured mount is in use (no ground fit yet, fits that
    agree with it, or estimation off); ``seen`` is the filtered ground-plane estimate
    (height m, pitch deg, roll deg), None before the first accepted fit.
    """

    height_m: float
    pitch_deg: float
    roll_deg: float
    estimated: bool
    fits: int = 0
    rejected: int = 0
    seen: tuple[float, float, float] | None = None

    def as_dict(self) -> dict[str, object]:
        return {
            "height_m": self.height_m,
            "pitch_deg": self.pitch_deg,
            "roll_deg": self.roll_deg,
            "estimated": self.estimated,
            "fits": self.fits,
            "rejected": self.rejected,
            "seen": None if self.seen is None else [round(v, 4) for v in self.seen],
        }


class BlockPhase(StrEnum):
    """Where whole-block driving is (:class:`vinenav.core.block.BlockFollower`)."""

    FOLLOW_ROW = "follow_row"
    ROW_END = "row_end"
    EXIT = "exit"
    TURN = "turn"
    ENTER = "enter"
    DONE = "done"
    STOPPED = "stopped"


@dataclass(frozen=True)
class BlockState:
    """Whole-block driving's state on one frame: the phase, the row being driven (1-based,
    of ``rows``), the headland turns finished, and why it stopped (STOPPED, DONE)."""

    phase: BlockPhase
    row: int
    rows: int
    turns: int = 0
    why: str = ""

    def text(self) -> str:
        """``block follow_row row 2/6`` (and the reason of a stop): the Command's reason
        prefix."""
        out = f"block {self.phase.value} row {self.row}/{self.rows}"
        return f"{out}: {self.why}" if self.why else out

    def as_dict(self) -> dict[str, object]:
        return {
            "phase": self.phase.value,
            "row": self.row,
            "rows": self.rows,
            "turns": self.turns,
            "why": self.why,
        }


@dataclass(frozen=True)
class RowEnd:
    """Where the lane's canopy walls end ahead (:mod:`vinenav.core.rowend`), for one frame.

    ``distance_m``: the estimated distance ahead of the base footprint centre, along the
    lane, to where the walls end; None when the walls continue beyond the range the depth
    sees, or are not seen. ``ending``: the hysteresis state (the row end has been declared
    within ``row_end.trigger_m`` and the walls have not been seen continuing since).
    ``event``: True on exactly one frame per row, the one on which the row end is declared.
    ``rows``: row ends declared since the last reset.
    """

    distance_m: float | None
    ending: bool
    event: bool
    rows: int

    def as_dict(self) -> dict[str, object]:
        return {
            "distance_m": None if self.distance_m is None else round(self.distance_m, 3),
            "ending": self.ending,
            "event": self.event,
            "rows": self.rows,
        }


@dataclass(frozen=True)
class Command:
    """An immutable velocity command with its provenance."""

    linear_m_s: float
    angular_rad_s: float
    source: Source
    reason: str
    d_px: float | None = None
    window: Window | None = None
    probabilities: tuple[float, ...] | None = None
    elapsed_s: float = 0.0
    #: The camera mount the obstacle check and lane term used (None: not planned).
    mount: MountState | None = None
    #: The row-end state (None: no depth was read for this command).
    row_end: RowEnd | None = None
    #: Lane centre offset (m, REP 103: > 0 the robot is left of the lane centre), from the
    #: lane estimate where it was computed.
    lateral_m: float | None = None
    #: Heading error towards the row end, atan(d_px / fx) with REP 103's sign: > 0 the row
    #: end lies to the left (turning left reduces it); None without a window.
    heading_rad: float | None = None
    #: Whole-block driving's state (None: the planner alone drives).
    block: BlockState | None = None

    @staticmethod
    def stop(reason: str, source: Source = Source.STOP, elapsed_s: float = 0.0) -> Command:
        """Zero velocity, with the reason the robot was stopped."""
        return Command(0.0, 0.0, source, reason, elapsed_s=elapsed_s)

    @property
    def is_stop(self) -> bool:
        return self.linear_m_s == 0.0 and self.angular_rad_s == 0.0

    def as_dict(self) -> dict[str, object]:
        return {
            "linear": self.linear_m_s,
            "angular": self.angular_rad_s,
            "source": self.source.value,
            "reason": self.reason,
        }


@dataclass(frozen=True)
class Prediction:
    """What the CNN says about one frame.

    ``probabilities`` (3,) over :data:`LABELS`; ``bearing_rad`` the direction of the row in
    the camera frame (REP 103: > 0 when the row runs left of the optical axis, so turning by
    + k x bearing steers onto it; a "left" view has a negative bearing), None for models
    without a heading output; ``confidence`` the top probability.
    """

    probabilities: np.ndarray
    bearing_rad: float | None = None
    confidence: float = 0.0

    @staticmethod
    def of(probabilities: np.ndarray, bearing_rad: float | None = None) -> Prediction:
        p = np.asarray(probabilities, dtype=np.float64).reshape(-1)
        conf = float(np.max(p)) if p.size else 0.0
        return Prediction(p, None if bearing_rad is None else float(bearing_rad), conf)


@runtime_checkable
class Classifier(Protocol):
    """Backup layer: an RGB frame (H x W x 3 uint8, RGB order) to class probabilities.

    ``predict`` returns a float array of shape (3,) over :data:`LABELS` that sums to 1.
    """

    @property
    def labels(self) -> tuple[str, ...]: ...

    def predict(self, rgb: np.ndarray) -> np.ndarray: ...


@runtime_checkable
class HeadingClassifier(Classifier, Protocol):
    """A classifier that may also estimate the row's bearing (:class:`Prediction`); the
    planner uses :meth:`infer` where a classifier has it, :meth:`predict` otherwise."""

    def infer(self, rgb: np.ndarray) -> Prediction: ...
