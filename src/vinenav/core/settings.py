"""The core components' configuration dataclasses, with the paper's values as defaults.

The camera (intrinsics, range, mount) is :mod:`vinenav.core.camera`'s.

Units are in the names (``_mm``, ``_m_s``, ``_rad_s``, ``_px``). Fractions are of the frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vinenav.config import ConfigError, load, spec
from vinenav.core.camera import CameraConfig
from vinenav.core.frames import DEFAULT_MAX_FRAME_PIXELS, MAX_FRAME_SIDE_PX, MIN_FRAME_SIDE_PX

#: The absolute command limits (``control.max_linear_m_s`` / ``max_angular_rad_s`` at most).
MAX_LINEAR_M_S = 2.0
MAX_ANGULAR_RAD_S = 4.0
#: ``control.max_*_accel``: above this an acceleration limit limits nothing (m/s^2, rad/s^2).
MAX_ACCEL = 100.0
#: ``obstacle.near_mm`` at most 10 m (the D435i's range); ``obstacle.min_pixels`` at most a
#: quarter of the 640 x 480 reference frame (more would only switch the stop off, which
#: ``obstacle.enabled`` does explicitly).
MAX_NEAR_MM = 10_000
MAX_OBSTACLE_PIXELS = 640 * 480 // 4
#: The CNN's class commands (``cnn.left`` ...).
CNN_COMMANDS = ("left", "center", "right")


@dataclass(frozen=True)
class DetectorConfig:
    """Depth-window detector (paper, Algorithm 1)."""

    far_ratio: float = spec(
        0.5,
        "far field = depth above this fraction of the frame's maximum valid depth",
        gt=0.0,
        lt=1.0,
    )
    min_area_fraction: float = spec(
        0.01, "windows smaller than this fraction of the frame are rejected", ge=0.0, le=1.0
    )
    min_valid_fraction: float = spec(
        0.3,
        "frames with fewer valid depth pixels than this fraction give no window",
        ge=0.0,
        le=1.0,
    )
    min_ground_valid_fraction: float = spec(
        0.55,
        "a frame under min_valid_fraction still gives a window when this fraction of the part "
        "below the horizon reads (sky_cut on: the sky reads nothing by nature; 1 = off)",
        ge=0.0,
        le=1.0,
    )
    max_percentile: float = spec(
        99.0,
        "the frame's maximum depth is this percentile of its valid depths (robust to speckle)",
        gt=0.0,
        le=100.0,
    )
    downsample: int = spec(4, "the mask is built on every n-th row and column (speed)", ge=1, le=16)
    sky_cut: bool = spec(
        True,
        "ignore far field well above the horizon, where the sky joins the row end (off = paper)",
    )
    horizon_row_fraction: float = spec(
        0.5,
        "image row of the horizon as a fraction of the height (level camera: cy / height)",
        ge=0.0,
        le=1.0,
    )
    sky_margin_fraction: float = spec(
        0.1,
        "far field more than this fraction of the height above the horizon is ignored",
        ge=0.0,
        le=1.0,
    )
    min_border_ratio: float = spec(
        0.7,
        "a far region whose surroundings are nearer than this fraction of the threshold is a "
        "hole in the canopy, not the row end (0 = off = paper)",
        ge=0.0,
        le=1.0,
    )
    column_profile: float = spec(
        0.5,
        "window columns: those where the far region is at least this fraction of its tallest "
        "column (drops far field seen low through the trunks; 0 = off = the whole bounding box)",
        ge=0.0,
        le=1.0,
    )
    washout_row_fraction: float = spec(
        0.65,
        "the ground zone for the washout test: image rows below this fraction of the height",
        ge=0.0,
        lt=1.0,
    )
    washout_invalid_fraction: float = spec(
        1.0,
        "a frame whose ground zone has more than this fraction without a reading is washed out "
        "by sunlight: no window (1 = off: a sunlit patch on the ground leaves the row end "
        "readable; washout_fragments judges what survives instead)",
        ge=0.0,
        le=1.0,
    )
    open_above_horizon: bool = spec(
        True,
        "no reading between the horizon and the sky cut counts as far field: beyond range or "
        "sky, seen over the lane (off = paper: only readings count)",
    )
    drop_capped: bool = spec(
        True,
        "far field with two vertically adjacent readings nearer than min_border_ratio x the "
        "threshold above it in its column is seen under or through a nearer surface (trunks "
        "under the canopy, canopy holes), not the row end, which is open above (off = paper)",
    )
    washout_fragments: bool = spec(
        True,
        "a frame whose far field lies mostly in pieces smaller than the area threshold is "
        "washed out by sunlight (the fragments it leaves): no window (off = paper)",
    )
    core_ratio: float = spec(
        0.9,
        "the window's columns are the far region's core: depth above this fraction of the "
        "frame's maximum, or no reading (beyond range), inside the region (0 = off)",
        ge=0.0,
        le=1.0,
    )
    max_width_fraction: float = spec(
        0.9,
        "a far region wider than this fraction of the frame is open field, not a row end",
        gt=0.0,
        le=1.0,
    )


@dataclass(frozen=True)
class ControlConfig:
    """Parabolic control law (paper, equations 2 and 3) and optional shaping."""

    max_linear_m_s: float = spec(1.0, "linear velocity at d = 0", ge=0.0, le=MAX_LINEAR_M_S)
    max_angular_rad_s: float = spec(
        1.0, "angular velocity at |d| = w/2", ge=0.0, le=MAX_ANGULAR_RAD_S
    )
    smoothing_alpha: float = spec(
        1.0, "exponential filter weight of the newest command (1 = no smoothing)", gt=0.0, le=1.0
    )
    max_linear_accel_m_s2: float = spec(
        0.0, "linear acceleration limit, 0 = none", ge=0.0, le=MAX_ACCEL
    )
    max_angular_accel_rad_s2: float = spec(
        0.0, "angular acceleration limit, 0 = none", ge=0.0, le=MAX_ACCEL
    )


@dataclass(frozen=True)
class LaneConfig:
    """Lane centring: a steering term from the canopy walls seen in the near-field depth.

    The paper's law steers at the row end, whose image position hardly moves when the robot
    is off the lane centre but parallel to it; this term measures the walls' lateral position
    a few metres ahead (metric back-projection, as the obstacle check) and steers towards the
    middle between them. ``gain_rad_s_per_m`` = 0 turns it off (the paper's controller).
    """

    gain_rad_s_per_m: float = spec(
        2.0,
        "angular velocity per metre of lane-centre offset ahead (0 = off = paper)",
        ge=0.0,
        le=20.0,
    )
    min_range_m: float = spec(1.5, "walls are looked for from this depth ...", gt=0.0)
    max_range_m: float = spec(5.0, "... to this depth", gt=0.0, le=20.0)
    min_height_m: float = spec(
        0.3, "wall points are at least this high above the ground", ge=0.0, le=5.0
    )
    max_height_m: float = spec(1.6, "and at most this high", gt=0.0, le=5.0)
    min_wall_offset_m: float = spec(
        0.45,
        "points nearer than this to the optical axis are not walls (an obstacle in the lane, "
        "the row end): the robot must not swerve round what the obstacle stop handles",
        ge=0.0,
        le=5.0,
    )
    inner_percentile: float = spec(
        80.0,
        "a wall's inner edge: this percentile of its points' distance towards the lane centre",
        gt=0.0,
        lt=100.0,
    )
    min_points: int = spec(
        8,
        "each wall needs this many points (on the downsampled grid) or the term is off",
        ge=1,
        le=100_000,
    )
    bin_m: float = spec(
        0.5, "the walls' direction: edges measured per depth bin this deep", ge=0.01, le=20.0
    )
    min_bin_points: int = spec(
        3, "a depth bin needs this many points of its wall", ge=1, le=100_000
    )
    max_slope_disagreement: float = spec(
        0.08,
        "the two walls' edge lines must agree in slope (tan) within this, or the direction is "
        "not trusted and the term steers at the walls' centre where they are seen",
        ge=0.0,
        le=10.0,
    )
    lookahead_m: float = spec(
        1.5,
        "steer towards the lane centre this far ahead (the walls' centre moved along their "
        "direction); shorter corrects an offset sooner, longer damps more",
        ge=0.0,
        le=20.0,
    )
    max_offset_m: float = spec(0.6, "the measured offset is clamped to +- this", gt=0.0, le=5.0)
    downsample: int = spec(
        8, "wall points come from every n-th row and column (walls are metres wide)", ge=1, le=16
    )

    def __post_init__(self) -> None:
        for low, high in (("min_range_m", "max_range_m"), ("min_height_m", "max_height_m")):
            if getattr(self, low) >= getattr(self, high):
                raise ConfigError(
                    f"{getattr(self, low)} must be below {high} ({getattr(self, high)})", key=low
                )


@dataclass(frozen=True)
class RowEndConfig:
    """Row-end detection (:mod:`vinenav.core.rowend`): where the lane's canopy walls end ahead.

    Distances are ahead of the base footprint centre (the camera's ``mount.forward_m``
    included). The row end is declared, once, when the walls are seen ending within
    ``trigger_m`` on ``min_frames`` frames in a row; it re-arms when they are seen continuing
    beyond ``release_m`` on as many frames (the next row).
    """

    enabled: bool = spec(True, "estimate the row end and fire the row-end event")
    trigger_m: float = spec(
        4.0, "declare the row end when the walls end this close ahead", gt=0.0, le=20.0
    )
    release_m: float = spec(
        5.0,
        "re-arm when the walls are seen continuing beyond this (the next row); above trigger_m",
        gt=0.0,
        le=20.0,
    )
    min_frames: int = spec(
        3, "frames in a row that must agree before declaring or re-arming", ge=1, le=100
    )
    min_range_m: float = spec(
        1.0, "wall points are looked for from this far ahead ...", gt=0.0, le=20.0
    )
    max_range_m: float = spec(
        7.0,
        "... to this far (stereo noise grows with the square of depth); walls that reach it "
        "continue",
        gt=0.0,
        le=20.0,
    )
    min_height_m: float = spec(
        0.5,
        "wall points are at least this high above the ground (canopy, trunks, posts)",
        ge=0.0,
        le=5.0,
    )
    max_height_m: float = spec(2.0, "and at most this high", gt=0.0, le=5.0)
    max_lateral_m: float = spec(
        4.0, "wall points lie within this of the camera's centre line", gt=0.0, le=20.0
    )
    agree_fraction: float = spec(
        0.15,
        "a wall point counts only if the pixel below reads within this fraction of its depth "
        "(lone noisy readings do not)",
        gt=0.0,
        le=1.0,
    )
    # At least 1 cm: finer steps would only make bins with nothing in them (and a range of
    # tiny steps overflows the bin count).
    bin_m: float = spec(0.25, "the walls are followed in steps this long", ge=0.01, le=5.0)
    min_bin_points: int = spec(
        2, "a step holds canopy with this many points (on the downsampled grid)", ge=1, le=100_000
    )
    max_gap_m: float = spec(
        1.0,
        "a gap in the walls shorter than this is a hole in the canopy, not the row end",
        ge=0.0,
        le=10.0,
    )
    max_wall_start_m: float = spec(
        4.0,
        "a side's canopy is a lane wall only if it starts this close ahead (canopy seen only "
        "farther off, past the row end, is the headland's edge or the next block)",
        gt=0.0,
        le=20.0,
    )
    end_percentile: float = spec(
        95.0,
        "the walls' end: this percentile of the forward distances of the last metre of canopy "
        "(robust to depth noise)",
        gt=0.0,
        le=100.0,
    )
    downsample: int = spec(6, "wall points come from every n-th column ...", ge=1, le=16)
    row_step_factor: int = spec(
        2,
        "... and every (downsample x this)-th row (along a wall depth changes from column to "
        "column; rows repeat a column's depth at other heights)",
        ge=1,
        le=8,
    )
    occluder_range_m: float = spec(
        2.0,
        "an object in the lane this close ahead hides the walls behind it: the frame is no "
        "row-end evidence (0 = off)",
        ge=0.0,
        le=20.0,
    )
    occluder_half_width_m: float = spec(
        0.35, "... when its points lie within this of the camera's centre line", gt=0.0, le=5.0
    )
    washout_drop: float = spec(
        0.2,
        "a frame whose sampled pixels read this share less often than the median of the last "
        "trusted frames is washed out (sunlight): no row-end evidence (1 = off)",
        gt=0.0,
        le=1.0,
    )
    washout_history: int = spec(
        5,
        "trusted frames in that median (few: at the row end the share falls steadily, and a "
        "long median would lag behind it)",
        ge=1,
        le=1000,
    )
    run_out: bool = spec(
        True,
        "single-row mode: past the row-end event, where the depth window is lost (the open "
        "headland), drive straight on to the estimated row end, then stop with the reason "
        "'row end' (the block follower drives the headland itself)",
    )
    run_out_speed_m_s: float = spec(
        0.3, "the run-out's speed (capped at control.max_linear_m_s)", gt=0.0, le=2.0
    )

    def __post_init__(self) -> None:
        for low, high in (
            ("min_range_m", "max_range_m"),
            ("min_height_m", "max_height_m"),
            ("trigger_m", "release_m"),
            ("min_range_m", "max_wall_start_m"),
        ):
            if getattr(self, low) >= getattr(self, high):
                raise ConfigError(
                    f"{getattr(self, low)} must be below {high} ({getattr(self, high)})", key=low
                )
        if self.release_m > self.max_range_m:
            raise ConfigError(
                f"{self.release_m} must not exceed max_range_m ({self.max_range_m}): walls "
                "beyond the range are never seen",
                key="release_m",
            )


@dataclass(frozen=True)
class ObstacleConfig:
    """Obstacle stop: enough near pixels inside the robot's corridor, above the ground (metric)."""

    enabled: bool = spec(True, "check for obstacles before anything else")
    near_mm: int = spec(800, "pixels nearer than this count as obstacle", gt=0, le=MAX_NEAR_MM)
    min_pixels: int = spec(
        400,
        "stop when more obstacle pixels than this (given at 640x480, scaled by frame area; "
        "at most a quarter of that frame)",
        ge=0,
        le=MAX_OBSTACLE_PIXELS,
    )
    corridor_half_width_m: float = spec(
        0.315,
        "obstacle pixels lie within this of the camera's centre line (Jackal 0.215 + 0.10 m)",
        gt=0.0,
        le=5.0,
    )
    ground_clearance_m: float = spec(
        0.15,
        "only points higher than this above the ground count (ground, mount/pitch errors)",
        ge=0.0,
        le=2.0,
    )
    downsample: int = spec(
        4,
        "count obstacle pixels on every n-th row and column, scaled by n^2 (speed; the "
        "detector's grid at 4; 1 = every pixel); given at 640x480, a smaller frame is "
        "sampled finer (n scaled by its side)",
        ge=1,
        le=4,
    )
    roi_x: tuple[float, float] = spec((0.0, 1.0), "outer bound: columns as fractions of the width")
    roi_y: tuple[float, float] = spec((0.0, 1.0), "outer bound: rows as fractions of the height")

    def __post_init__(self) -> None:
        for name in ("roi_x", "roi_y"):
            lo, hi = getattr(self, name)
            if not 0.0 <= lo < hi <= 1.0:
                raise ConfigError(f"{[lo, hi]} must satisfy 0 <= low < high <= 1", key=name)


@dataclass(frozen=True)
class CnnControlConfig:
    """The CNN backup's controller: class commands, or steering from the row bearing.

    ``controller`` proportional steers k x the model's row bearing where the model gives one
    (the paper's three class commands otherwise); classes always uses the three commands."""

    min_confidence: float = spec(
        0.6,
        "below this top probability the robot stops (a calibrated probability for models "
        "whose sidecar has a temperature)",
        ge=0.0,
        le=1.0,
    )
    controller: str = spec(
        "proportional",
        "proportional: angular = bearing_gain x the model's row bearing (models with a heading "
        "output; others use the class commands); classes: the paper's three commands",
        choices=("proportional", "classes"),
    )
    bearing_gain_rad_s_per_rad: float = spec(
        1.2, "proportional controller: angular rad/s per rad of row bearing", ge=0.0, le=10.0
    )
    bearing_linear_m_s: float = spec(
        0.4, "proportional controller: forward speed", ge=0.0, le=MAX_LINEAR_M_S
    )
    bearing_filter: float = spec(
        0.3,
        "proportional controller: weight of each frame's bearing against the heading carried "
        "from the last frames on the planner's own commands (1 = the raw bearing)",
        gt=0.0,
        le=1.0,
    )
    lateral_gain_rad_s_per_m: float = spec(
        0.8,
        "proportional controller: angular rad/s per metre of the lane offset the depth layer "
        "last measured, carried on the commands since (0 = off)",
        ge=0.0,
        le=10.0,
    )
    depth_filter: float = spec(
        0.2,
        "proportional controller: weight of each depth frame's lane offset and heading against "
        "the ones carried on the commands (1 = the last frame's; the lane offset of one frame "
        "is noisy)",
        gt=0.0,
        le=1.0,
    )
    lateral_memory_s: float = spec(
        10.0,
        "proportional controller: the remembered offset's weight decays as exp(-age / this)",
        gt=0.0,
        le=600.0,
    )
    gate: str = spec(
        "adjacent",
        "proportional controller: when a frame is a row to drive on: top (the top class reaches "
        "min_confidence) or adjacent (the larger of left+center and center+right reaches "
        "min_adjacent_mass: a view between two neighbouring classes is still a row); the class "
        "commands always gate on the top class",
        choices=("top", "adjacent"),
    )
    min_adjacent_mass: float = spec(
        0.85,
        "gate adjacent: the least max(left+center, center+right) to drive on (uniform "
        "probabilities give 2/3)",
        ge=0.5,
        le=1.0,
    )
    hold_s: float = spec(
        3.0,
        "proportional controller: after a frame that passed the gate (or a depth command), "
        "frames that fail it steer on the carried heading for up to this long (0 = stop at "
        "once); the obstacle stop comes first",
        ge=0.0,
        le=10.0,
    )
    max_angular_rad_s: float = spec(
        1.0,
        "proportional controller: the backup's angular limit (control.max_angular_rad_s "
        "bounds it too)",
        ge=0.0,
        le=MAX_ANGULAR_RAD_S,
    )
    left: tuple[float, float] = spec(
        (0.3, -0.5),
        "camera points at the left side: turn right [linear, angular] (within control's limits)",
    )
    center: tuple[float, float] = spec(
        (0.5, 0.0), "camera points along the row: drive forward [linear, angular]"
    )
    right: tuple[float, float] = spec(
        (0.3, 0.5), "camera points at the right side: turn left [linear, angular]"
    )
    cue: str = spec(
        "fuse",
        "the geometric cue (the row's vanishing point in the RGB frame, vinenav.core.vanishing): "
        "off, fuse (with the network, weighted by confidence), or alone (no network needed)",
        choices=("off", "fuse", "alone"),
    )
    cue_weight: float = spec(
        1.0, "weight of the cue's confidence against the network's in fuse", ge=0.0, le=10.0
    )
    cue_boundary_deg: float = spec(
        10.0, "the cue's class boundary: |bearing| below it is center", gt=0.0, lt=60.0
    )

    def __post_init__(self) -> None:
        # The absolute bounds of ControlConfig; VinenavConfig checks against the configured ones.
        for name in CNN_COMMANDS:
            check_command(
                name, getattr(self, name), MAX_LINEAR_M_S, MAX_ANGULAR_RAD_S, "the largest control."
            )


@dataclass(frozen=True)
class PlannerConfig:
    """How the layers are combined."""

    mode: str = spec(
        "dual", "dual (depth then CNN), depth only, or cnn only", choices=("dual", "depth", "cnn")
    )
    model: str = spec("default", "ONNX model for the CNN backup: 'default', a path, or 'none'")
    max_frozen_s: float = spec(
        0.5,
        "stop when the camera is frozen this long: the same frame while the stamps advance "
        "(stamp time), or the same stamp (wall time); 0 = off",
        ge=0.0,
        le=60.0,
    )
    max_frame_pixels: int = spec(
        DEFAULT_MAX_FRAME_PIXELS,
        "depth frames with more pixels are refused (a stop), before any pixel is read",
        ge=MIN_FRAME_SIDE_PX * MIN_FRAME_SIDE_PX,
        le=MAX_FRAME_SIDE_PX * MAX_FRAME_SIDE_PX,
    )
    providers: tuple[str, ...] = spec(
        ("cpu",),
        "ONNX Runtime execution providers in order (cpu, cuda, tensorrt, openvino or a full "
        "name); CPU is always last; one this onnxruntime build lacks stops with the reason",
    )
    threads: int = spec(1, "CNN inference threads (the planner shares a small CPU)", ge=1, le=64)
    trt_cache_dir: str = spec(
        "",
        "TensorRT engine cache folder (built once, reused on the next start); '' for none",
    )


@dataclass(frozen=True)
class BlockConfig:
    """Whole-block driving (:class:`vinenav.core.block.BlockFollower`): the serpentine of
    ``rows`` rows, each turn going ``skip`` lanes over, first to the ``first`` side."""

    rows: int = spec(6, "rows to drive in the block (the first one included)", ge=1, le=1000)
    skip: int = spec(1, "each headland turn goes this many lanes over", ge=1, le=10)
    first: str = spec("left", "the first turn's side", choices=("left", "right"))
    headland_m: float = spec(
        5.0, "headland depth: from the row ends to the headland's outer edge", ge=4.0, le=8.0
    )
    row_spacing_m: float = spec(
        2.5, "lane centre to lane centre (the block's planting plan)", ge=1.0, le=6.0
    )
    turn_speed_m_s: float = spec(
        0.5, "linear speed in the headland (capped at control.max_linear_m_s)", gt=0.0, le=2.0
    )
    min_turn_radius_m: float = spec(
        0.6,
        "the tightest turn the robot drives; a U-turn narrower than this becomes a bulb turn "
        "that uses more of the headland",
        ge=0.0,
        le=10.0,
    )
    exit_m: float = spec(
        1.2,
        "drive this far past the row end before turning (the footprint clears the canopy)",
        ge=0.3,
        le=5.0,
    )
    edge_margin_m: float = spec(
        0.6, "the turn stays this far from the headland's outer edge", ge=0.0, le=5.0
    )
    enter_budget_m: float = spec(
        3.0,
        "after the turn, stop (and say why) when the next row's entrance is not found within "
        "this distance",
        gt=0.0,
        le=20.0,
    )
    enter_frames: int = spec(
        3,
        "the entrance is found: window and lane walls in this many frames in a row",
        ge=1,
        le=100,
    )
    enter_blocked_s: float = spec(
        4.0,
        "after the turn, the obstacle stop holding the robot this long stops it for good (and "
        "says why): the entrance is blocked, or the turn ended in front of a canopy end",
        gt=0.0,
        le=600.0,
    )
    min_row_m: float = spec(
        3.0, "a row end is not believed in a row's first metres (the entrance)", ge=0.0, le=50.0
    )
    turn_timeout_s: float = spec(
        90.0, "stop (and say why) when a turn takes longer than this", gt=0.0, le=600.0
    )
    lookahead_m: float = spec(
        0.6, "the turn's pure-pursuit look-ahead (shortened on tight arcs)", gt=0.0, le=5.0
    )
    max_odom_jump_m: float = spec(
        0.5,
        "odometry that moves more than this beyond what the speed limit allows between two "
        "frames (or turns 0.5 rad beyond it) is implausible: stop",
        gt=0.0,
        le=10.0,
    )
    stop_end_m: float = spec(
        6.0,
        "a planner stop for want of a window, with the walls seen ending within this ahead, "
        "is the row end (a see-through canopy's last metres; 0 = off)",
        ge=0.0,
        le=20.0,
    )
    wrong_row_check_m: float = spec(
        3.0,
        "this far into a row entered after a turn, its lane centre (the lane estimates placed "
        "by odometry) must lie within half a row spacing of the planned one, else stop: the "
        "wrong row, or odometry that drifted in the turn (0 = off)",
        ge=0.0,
        le=50.0,
    )


@dataclass(frozen=True)
class VinenavConfig:
    """Everything the planner needs."""

    camera: CameraConfig = field(default_factory=CameraConfig)
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    lane: LaneConfig = field(default_factory=LaneConfig)
    obstacle: ObstacleConfig = field(default_factory=ObstacleConfig)
    row_end: RowEndConfig = field(default_factory=RowEndConfig)
    cnn: CnnControlConfig = field(default_factory=CnnControlConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    block: BlockConfig = field(default_factory=BlockConfig)

    def __post_init__(self) -> None:
        # Across sections: a CNN command beyond the control limits would bypass them.
        for name in CNN_COMMANDS:
            check_command(
                f"cnn.{name}",
                getattr(self.cnn, name),
                self.control.max_linear_m_s,
                self.control.max_angular_rad_s,
                "control.",
            )


def check_command(
    key: str, value: tuple[float, float], max_linear: float, max_angular: float, where: str
) -> None:
    """A ConfigError (naming ``key``) unless ``value`` = (linear, angular) lies within
    0 <= linear <= ``max_linear`` and |angular| <= ``max_angular``; ``where`` prefixes the
    limits' names in the message (``"control."``, ``"the largest control."``)."""
    linear, angular = value
    shown = [linear, angular]
    if not linear >= 0.0:
        raise ConfigError(f"{shown}: linear {linear} m/s is negative (never reverse)", key=key)
    if not linear <= max_linear:
        raise ConfigError(
            f"{shown}: linear {linear} m/s is above {where}max_linear_m_s ({max_linear})",
            key=key,
        )
    if not abs(angular) <= max_angular:
        raise ConfigError(
            f"{shown}: angular {angular} rad/s is beyond {where}max_angular_rad_s "
            f"({max_angular}) in magnitude",
            key=key,
        )


def load_config(
    path: str | Path | None = None, overrides: Sequence[tuple[str, Any]] = ()
) -> VinenavConfig:
    """The planner's configuration (its sections of the file at ``path``, defaults if None):
    the Python API's shorthand for :func:`vinenav.config.load` ``(path, ["planner"])``."""
    cfg: VinenavConfig = load(path, ["planner"], overrides)["planner"]
    return cfg
