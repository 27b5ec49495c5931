"""The RGB-D camera, once: its intrinsics, range, alignment and where it is mounted on the robot.

The obstacle check, the lane-centring term and the simulator read the mount from here, so
the planner's geometry and the simulated camera cannot disagree.

The mount is given relative to the base footprint centre on the ground (REP 103 base frame:
x forward, y left, z up). Angles: ``pitch_deg`` > 0 looks up (vinenav's convention since the
first release), ``roll_deg`` > 0 tilts the image's right side down (REP 103: a positive
rotation about the forward axis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from vinenav.config import spec
from vinenav.core.frames import MAX_FRAME_SIDE_PX, MIN_FRAME_SIDE_PX
from vinenav.errors import ConfigError

#: A focal length lies within this range times its image side (in pixels).
FOCAL_RANGE: tuple[float, float] = (0.1, 10.0)
#: The principal point lies within this range times its image side: near the centre, as a
#: real lens's does (0.5 normalised, or the centre of a larger calibration, is refused).
PRINCIPAL_RANGE: tuple[float, float] = (0.25, 0.75)


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in OpenCV's convention (cx, cy from the top-left pixel corner).

    Bounded so that a mistake cannot switch the obstacle stop off (a principal point outside
    the image, a normalised focal length): the size within the planner's frame limits
    (:mod:`vinenav.core.frames`), the principal point in the central half of the image
    (so 0 <= cx < width, 0 <= cy < height), and each focal length within 0.1 to 10 times
    its image side (about 157 to 6 degrees of field of view).
    """

    width: int = spec(640, "image width in pixels", ge=MIN_FRAME_SIDE_PX, le=MAX_FRAME_SIDE_PX)
    height: int = spec(480, "image height in pixels", ge=MIN_FRAME_SIDE_PX, le=MAX_FRAME_SIDE_PX)
    fx: float = spec(387.342498779297, "focal length x in pixels", gt=0)
    fy: float = spec(387.342498779297, "focal length y in pixels", gt=0)
    cx: float = spec(321.910675048828, "principal point x in pixels (within the central half)")
    cy: float = spec(236.759078979492, "principal point y in pixels (within the central half)")

    def __post_init__(self) -> None:
        for centre, side in (("cx", "width"), ("cy", "height")):
            low, high = PRINCIPAL_RANGE
            value, size = getattr(self, centre), getattr(self, side)
            if not _within(value, low * size, high * size):
                raise ConfigError(
                    f"{value} is outside the central half of the image ({low * size:g} to "
                    f"{high * size:g} px for {side} {size}; a normalised value or one for "
                    "another resolution?)",
                    key=centre,
                )
        for focal, side in (("fx", "width"), ("fy", "height")):
            low, high = FOCAL_RANGE
            value, size = getattr(self, focal), getattr(self, side)
            if not _within(value, low * size, high * size):
                raise ConfigError(
                    f"{value} is outside {low:g} to {high:g} x {side} "
                    f"({low * size:g} to {high * size:g} px)",
                    key=focal,
                )


def _within(value: float, low: float, high: float) -> bool:
    # A relative 1e-9 of slack: scaled() moves a value at a bound by a rounding error.
    slack = 1e-9 * abs(high)
    return low - slack <= value <= high + slack


def scaled(intr: Intrinsics, width: int, height: int) -> Intrinsics:
    """Intrinsics of the same lens when the image is resized (squashed) to width x height."""
    sx, sy = width / intr.width, height / intr.height
    return replace(
        intr,
        width=width,
        height=height,
        fx=intr.fx * sx,
        fy=intr.fy * sy,
        cx=intr.cx * sx,
        cy=intr.cy * sy,
    )


def _depth_intrinsics() -> Intrinsics:
    # Paper, Table 4, "Depth" column (D435i at 640x480).
    return Intrinsics()


def _color_intrinsics() -> Intrinsics:
    # Paper, Table 4, "Color" column (D435i at 640x480).
    return Intrinsics(fx=617.42242431640, fy=617.789978027344, cx=316.722351074219, cy=244.21875)


@dataclass(frozen=True)
class CameraMount:
    """Where the camera's optical centre sits on the robot and how it is tilted."""

    height_m: float = spec(0.45, "optical centre above the ground", gt=0.05, le=5.0)
    pitch_deg: float = spec(0.0, "pitch, positive looks up", ge=-45.0, le=45.0)
    roll_deg: float = spec(
        0.0, "roll about the optical axis, positive tilts the right side down", ge=-45.0, le=45.0
    )
    forward_m: float = spec(0.20, "ahead of the base footprint centre", ge=-1.0, le=1.0)
    lateral_m: float = spec(0.0, "left of the base footprint centre line", ge=-0.5, le=0.5)


@dataclass(frozen=True)
class MountEstimateConfig:
    """The camera mount estimated from the ground plane (``camera.mount_estimate``)."""

    enabled: bool = spec(
        True, "estimate height, pitch and roll from the ground (off: the configured mount)"
    )
    every_n_frames: int = spec(
        5,
        "fit the ground on every n-th frame (speed; 5: twice a second at 10 Hz, so a changed "
        "mount is followed within a second)",
        ge=1,
        le=1000,
    )
    grid_px: int = spec(16, "ground points from every n-th row and column", ge=1, le=64)
    top_row_fraction: float = spec(
        0.5, "ground points from this fraction of the image height down", ge=0.0, lt=1.0
    )
    min_range_m: float = spec(0.3, "ground points from this depth ...", gt=0.0)
    max_range_m: float = spec(
        4.0, "... to this depth (stereo noise grows with the square of depth)", gt=0.0, le=20.0
    )
    inlier_m: float = spec(0.03, "points within this of a plane count for it", gt=0.0, le=0.5)
    hypotheses: int = spec(48, "RANSAC planes tried per fit", ge=1, le=1000)
    min_points: int = spec(40, "a fit needs at least this many ground points (inliers)", ge=3)
    min_inlier_fraction: float = spec(
        0.3, "and this fraction of the candidate points must lie on it", ge=0.0, le=1.0
    )
    max_height_error_m: float = spec(
        0.8,
        "fits more than this from the configured height are refused (a camera mounted 0.3-1.2 m "
        "up is found from the 0.45 m default)",
        gt=0.0,
        le=2.0,
    )
    max_angle_error_deg: float = spec(
        10.0, "fits tilted more than this from the configured mount are refused", gt=0.0, le=45.0
    )
    alpha: float = spec(0.3, "exponential filter weight of the newest fit", gt=0.0, le=1.0)
    update_height_m: float = spec(
        0.02, "the planner changes its mount when the estimate moves more than this ...", ge=0.0
    )
    update_angle_deg: float = spec(0.5, "... or more than this in pitch or roll", ge=0.0)

    def __post_init__(self) -> None:
        if self.min_range_m >= self.max_range_m:
            raise ConfigError(
                f"{self.min_range_m} must be below max_range_m ({self.max_range_m})",
                key="min_range_m",
            )


@dataclass(frozen=True)
class CameraConfig:
    """The RGB-D camera: Intel RealSense D435i at 640x480, and its mount."""

    depth: Intrinsics = field(default_factory=_depth_intrinsics, metadata={"help": "depth stream"})
    color: Intrinsics = field(default_factory=_color_intrinsics, metadata={"help": "colour stream"})
    max_depth_mm: int = spec(
        8000, "readings beyond this count as no reading (paper: 0..8 m)", gt=0, le=65535
    )
    aligned: bool = spec(True, "depth is aligned to colour (the authors' node used aligned depth)")
    mount: CameraMount = field(
        default_factory=CameraMount, metadata={"help": "where the camera sits on the robot"}
    )
    mount_estimate: MountEstimateConfig = field(
        default_factory=MountEstimateConfig,
        metadata={"help": "the mount checked against the ground plane (vinenav.core.ground)"},
    )


def frame_intrinsics(camera: CameraConfig) -> Intrinsics:
    """The intrinsics of the depth frame the planner sees: colour's when aligned, else depth's."""
    return camera.color if camera.aligned else camera.depth


def level_rays(
    frame: Intrinsics, rows: np.ndarray, cols: np.ndarray, roll_deg: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel (rows x cols), the ray's right and down components per metre of depth, in
    the camera frame with its roll undone (x right horizontal, y down in the pitch plane).

    Pixel (u, v) looks along ((u - cx) / fx, (v - cy) / fy, 1); rolled by r (right side
    down), that ray is (kx cos r - ky sin r, kx sin r + ky cos r, 1) in the unrolled frame.
    At r = 0 this is exactly (kx, ky): cos 0 = 1 and sin 0 = 0 in floating point too.
    """
    kx = (cols.astype(np.float64) - frame.cx) / frame.fx
    ky = (rows.astype(np.float64) - frame.cy) / frame.fy
    roll = math.radians(roll_deg)
    c, s = math.cos(roll), math.sin(roll)
    right = kx[None, :] * c - ky[:, None] * s
    down = kx[None, :] * s + ky[:, None] * c
    return right, down
