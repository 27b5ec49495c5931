"""Simulator settings: the vineyard, the robot, the camera, the sensor and the episodes.

Loaded with :func:`vinenav.config.from_mapping` like every vinenav config, from the
``sim:`` section of a YAML file (the other sections configure the planner).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from vinenav.config import spec
from vinenav.core.camera import CameraConfig
from vinenav.sim.sensor import SensorConfig
from vinenav.sim.vineyard import PRESETS


@dataclass(frozen=True)
class RobotConfig:
    """A differential-drive robot with the Clearpath Jackal's footprint and limits."""

    length_m: float = spec(0.508, "footprint length (Jackal: 0.508 m)", gt=0.0)
    width_m: float = spec(0.430, "footprint width (Jackal: 0.430 m)", gt=0.0)
    max_linear_m_s: float = spec(2.0, "top speed (Jackal: 2.0 m/s)", gt=0.0)
    max_angular_rad_s: float = spec(4.0, "top turn rate", gt=0.0)
    latency_s: float = spec(0.1, "delay from frame to command taking effect", ge=0.0, le=2.0)


@dataclass(frozen=True)
class OdometryConfig:
    """Simulated wheel odometry (:mod:`vinenav.sim.odometry`): how far it is from the
    truth."""

    scale_error_sd: float = spec(
        0.01, "per-episode linear scale error, standard deviation (0.01: 1 %)", ge=0.0, le=0.5
    )
    yaw_scale_error_sd: float = spec(
        0.02, "per-episode yaw-rate scale error, standard deviation", ge=0.0, le=0.5
    )
    yaw_bias_sd_rad_s: float = spec(
        0.002, "per-episode yaw-rate bias, standard deviation (rad/s)", ge=0.0, le=0.5
    )
    linear_noise_m_s: float = spec(
        0.01, "per-step noise on the measured speed (sd, m/s)", ge=0.0, le=1.0
    )
    angular_noise_rad_s: float = spec(
        0.01, "per-step noise on the measured turn rate (sd, rad/s)", ge=0.0, le=1.0
    )


@dataclass(frozen=True)
class SimBlockConfig:
    """A block world: ``rows`` rows driven as a serpentine (0: the single-row episode)."""

    rows: int = spec(0, "rows to drive (0 = one row, the row episode)", ge=0, le=100)
    skip: int = spec(1, "each headland turn goes this many lanes over", ge=1, le=10)
    first: str = spec("left", "the first turn's side", choices=("left", "right"))
    headland_m: float = spec(5.0, "headland depth beyond the row ends (fenced)", ge=2.0, le=50.0)
    end: str = spec(
        "last_row",
        "a block episode ends as the last row is left ('last_row'), or once the robot has "
        "also come to a stop after it ('stop': the driver's own end, e.g. the block "
        "follower's done)",
        choices=("last_row", "stop"),
    )

    @property
    def lanes(self) -> int:
        """Lanes the world needs: the driven ones and those skipped between them."""
        return max(1, (self.rows - 1) * self.skip + 1)

    @property
    def side(self) -> int:
        return 1 if self.first == "left" else -1


@dataclass(frozen=True)
class SimConfig:
    """One closed-loop episode and the world it runs in."""

    vineyard: str = spec("full_canopy", "vineyard preset", choices=tuple(PRESETS))
    row_length_m: float = spec(20.0, "row length; 0 draws 20-30 m per episode", ge=0.0, le=200.0)
    rows_per_side: int = spec(2, "rows on each side of the robot's lane", ge=1, le=6)
    control_rate_hz: float = spec(10.0, "planner / simulation rate", gt=0.0, le=100.0)
    image_scale: float = spec(
        1.0, "render at this fraction of 640x480 (tests use less)", gt=0.0, le=1.0
    )
    shadows: bool = spec(False, "sun shadows (about half the frame rate)")
    start_x_m: float = spec(1.0, "start this far into the row", ge=0.0)
    start_offset_m: float = spec(0.4, "start lateral offset drawn from +- this", ge=0.0, le=1.0)
    start_heading_deg: float = spec(15.0, "start heading error drawn from +- this", ge=0.0, le=60.0)
    row_end_margin_m: float = spec(
        3.0, "row completed this close to the row end (its end then fills the view)", ge=0.0
    )
    max_time_s: float = spec(0.0, "episode timeout; 0 = 4 s per metre of row + 10 s", ge=0.0)
    obstacle: str = spec(
        "", "obstacle in the lane: '', 'person' or 'box'", choices=("", "person", "box")
    )
    obstacle_offset_m: float = spec(
        0.1, "obstacle's lateral offset from the lane centre drawn from +- this", ge=0.0, le=1.0
    )
    obstacle_stop_s: float = spec(
        1.5, "standing still this long near an obstacle ends the episode", gt=0.0
    )
    stall_s: float = spec(
        5.0, "standing still this long without an obstacle ahead ends the episode", gt=0.0
    )
    robot: RobotConfig = field(default_factory=RobotConfig)
    block: SimBlockConfig = field(default_factory=SimBlockConfig)
    odometry: OdometryConfig = field(default_factory=OdometryConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    #: The simulated camera, mount included (``camera.mount``: where the renders are taken).
    camera: CameraConfig = field(default_factory=CameraConfig)

    def timeout_s(self, length_m: float) -> float:
        if self.max_time_s > 0:
            return self.max_time_s
        rows = max(1, self.block.rows)
        return rows * (4.0 * length_m + 10.0) + (rows - 1) * 60.0


def simulated_camera(
    sim: SimConfig, planner_camera: CameraConfig, sim_camera_given: bool
) -> tuple[SimConfig, str | None]:
    """The one rule for the simulated sensor: it is the planner's camera unless the file
    sets ``sim.camera``; one that differs from the planner's is kept (a deliberate
    mismatch experiment) and the warning returned says so, for the log and the report."""
    if not sim_camera_given:
        return replace(sim, camera=planner_camera), None
    if sim.camera == planner_camera:
        return sim, None
    return sim, (
        "sim.camera differs from the planner's camera: the simulated sensor is not the one "
        "the planner believes it has"
    )
