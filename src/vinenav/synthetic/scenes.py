"""Analytic vineyard-row frames (numpy only), for tests, the benchmarks and the sample frames.

A pinhole camera (the settings' depth intrinsics) in a lane between two canopy walls is ray
cast against flat geometry, so every expected value comes from geometry, not from the code
under test.

World frame (the row's): X to the right of the lane centre, Y up from the ground, Z forward
along the row. The camera sits at (``lateral_offset_m``, ``camera_height_m``, 0). Its yaw follows
ROS REP 103: positive when it is turned to the left (counter-clockwise seen from above, as the
data sets' "left" images at about +45 deg), so the row's vanishing point lies at column
cx + fx * tan(yaw). Its pitch is positive when tilted down; its roll (``roll_deg``) follows
:mod:`vinenav.core.camera`: positive tilts the image's right side down.

Canopy rows are slabs centred at X = +-(k + 1/2) * ``row_spacing_m`` (k = 0, 1), from the
ground (or ``canopy_bottom_m``, with trunks below) to ``canopy_height_m``, from behind the
camera to ``row_end_m``; beyond the row end lies open, flat headland. Holes go through the
inner slabs only, so through a hole the camera sees the next row (several metres away: far
field, which is what fools the paper's detector).
Readings beyond ``range_m`` become 0 (``beyond="invalid"``) or ``range_m``
(``beyond="far"``); the sky likewise (``sky``). Noise is Gaussian with sigma = ``noise_k`` *
z^2 (0.01 -> 2 % at 2 m, the D435i's order of magnitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from vinenav.core.camera import Intrinsics
from vinenav.errors import ConfigError

SKY_RGB = np.array([150, 195, 235], dtype=np.float32)
GROUND_RGB = np.array([120, 95, 65], dtype=np.float32)
CANOPY_RGB = np.array([45, 115, 40], dtype=np.float32)
FAR_CANOPY_RGB = np.array([30, 80, 30], dtype=np.float32)
OBSTACLE_RGB = np.array([200, 60, 40], dtype=np.float32)
MIN_RANGE_M = 0.2  # the D435i reads nothing nearer


@dataclass(frozen=True)
class RowScene:
    """One synthetic view down a vineyard lane."""

    row_spacing_m: float = 2.5
    canopy_height_m: float = 2.0
    canopy_thickness_m: float = 0.6
    #: The canopy's underside: below it only trunks (``trunk_width_m`` wide every
    #: ``trunk_spacing_m``), through which a low camera sees the next lanes.
    canopy_bottom_m: float = 0.0
    trunk_spacing_m: float = 1.2
    trunk_width_m: float = 0.1
    camera_height_m: float = 0.5
    row_end_m: float = 20.0
    lateral_offset_m: float = 0.0
    yaw_deg: float = 0.0
    pitch_deg: float = 0.0
    #: Roll about the optical axis, positive tilts the right side down (as ``CameraMount``).
    roll_deg: float = 0.0
    sky: str = "invalid"
    beyond: str = "invalid"
    range_m: float = 8.0
    holes: int = 0
    hole_size_m: tuple[float, float] = (0.3, 0.6)
    hole_distance_m: tuple[float, float] = (1.0, 6.0)
    #: Extra holes at given places: (side -1 left / +1 right, z0, z1, y0, y1) in metres.
    hole_boxes: tuple[tuple[float, float, float, float, float], ...] = ()
    invalid_fraction: float = 0.0
    #: Share of pixels replaced by a random reading (uniform over MIN_RANGE_M..range_m): the
    #: stereo matcher's outliers, which unlike invalid pixels do count as depth.
    speckle_fraction: float = 0.0
    noise_k: float = 0.0
    washout: float = 0.0
    #: Share of the washed-out pixels that still read (their true depth): sunlight leaves
    #: fragments and speckle, not a clean hole.
    washout_keep: float = 0.0
    #: Where the washed blobs lie: "anywhere", or "row_end" (the low sun ahead, down the row).
    washout_at: str = "anywhere"
    #: A box in the lane facing the camera: (centre X, distance Z, width, height) in metres.
    obstacle_m: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.sky not in ("invalid", "far"):
            raise ConfigError(f"must be 'invalid' or 'far', got {self.sky!r}", key="sky")
        if self.beyond not in ("invalid", "far"):
            raise ConfigError(f"must be 'invalid' or 'far', got {self.beyond!r}", key="beyond")
        half_lane = self.row_spacing_m / 2 - self.canopy_thickness_m / 2
        if abs(self.lateral_offset_m) >= half_lane:
            raise ConfigError(
                f"{self.lateral_offset_m} puts the camera inside the canopy "
                f"(the lane is +-{half_lane:.2f} m)",
                key="lateral_offset_m",
            )
        if self.washout_at not in ("anywhere", "row_end"):
            raise ConfigError(
                f"must be 'anywhere' or 'row_end', got {self.washout_at!r}", key="washout_at"
            )
        # A camera above a low canopy sees the canopy tops (rendered) and the next lanes.
        for name in ("camera_height_m", "canopy_height_m"):
            if not getattr(self, name) > 0.0:
                raise ConfigError(f"must be above the ground, got {getattr(self, name)}", key=name)
        if not 0.0 <= self.canopy_bottom_m < self.canopy_height_m:
            raise ConfigError(
                f"must be in [0, canopy_height_m), got {self.canopy_bottom_m}",
                key="canopy_bottom_m",
            )
        if not 0.0 < self.trunk_width_m <= self.trunk_spacing_m:
            raise ConfigError(
                f"must be in (0, trunk_spacing_m], got {self.trunk_width_m}", key="trunk_width_m"
            )
        for name in ("invalid_fraction", "speckle_fraction", "washout", "washout_keep"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"must be in [0, 1], got {getattr(self, name)}", key=name)

    def with_(self, **changes: object) -> RowScene:
        return replace(self, **changes)  # type: ignore[arg-type]


def _axes(scene: RowScene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The camera's right, down and forward unit vectors in the world frame."""
    # psi is the clockwise turn (to the right); yaw_deg follows REP 103 (counter-clockwise).
    psi, theta = -math.radians(scene.yaw_deg), math.radians(scene.pitch_deg)
    forward = np.array(
        [math.sin(psi) * math.cos(theta), -math.sin(theta), math.cos(psi) * math.cos(theta)]
    )
    right = np.array([math.cos(psi), 0.0, -math.sin(psi)])
    down = np.cross(right, forward)  # x cross z = -y: image rows grow downwards
    if scene.roll_deg:
        c, s = math.cos(math.radians(scene.roll_deg)), math.sin(math.radians(scene.roll_deg))
        right, down = c * right + s * down, c * down - s * right
    return right, down, forward


def project_column(scene: RowScene, intr: Intrinsics, x_m: float, z_m: float) -> float:
    """Image column (pixel-edge convention: pixel u spans [u, u+1)) of the world point
    (``x_m``, camera height, ``z_m``); ``z_m = inf`` gives the vanishing point of the row."""
    right, _, forward = _axes(scene)
    if math.isinf(z_m):
        rel = np.array([0.0, 0.0, 1.0])
    else:
        rel = np.array([x_m - scene.lateral_offset_m, 0.0, z_m])
    xc, zc = float(rel @ right), float(rel @ forward)
    if zc <= 0:
        raise ValueError("the point is behind the camera")
    return intr.cx + intr.fx * xc / zc + 0.5


def vanishing_column(scene: RowScene, intr: Intrinsics) -> float:
    """Column of the lane's vanishing point: cx + fx * tan(yaw) / cos(pitch) (+0.5)."""
    return project_column(scene, intr, 0.0, math.inf)


def lane_centre_column(scene: RowScene, intr: Intrinsics, z_m: float) -> float:
    """Column of the lane centre line at ``z_m`` metres along the row."""
    return project_column(scene, intr, 0.0, z_m)


def _rays(scene: RowScene, intr: Intrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u = (np.arange(intr.width, dtype=np.float32) - intr.cx) / intr.fx
    v = (np.arange(intr.height, dtype=np.float32) - intr.cy) / intr.fy
    right, down, forward = (a.astype(np.float32) for a in _axes(scene))
    # World direction of the ray through pixel (v, u), scaled so its camera-z component is 1:
    # the ray parameter t is then the depth reading itself.
    dx = forward[0] + u[None, :] * right[0] + v[:, None] * down[0]
    dy = forward[1] + u[None, :] * right[1] + v[:, None] * down[1]
    dz = forward[2] + u[None, :] * right[2] + v[:, None] * down[2]
    return dx, dy, dz


def _holes(scene: RowScene, rng: np.random.Generator) -> np.ndarray:
    """(n, 5) holes: side (-1 left, +1 right), z0, z1, y0, y1."""
    n = scene.holes
    side = rng.choice([-1.0, 1.0], size=n)
    size_z = rng.uniform(*scene.hole_size_m, size=n)
    size_y = rng.uniform(*scene.hole_size_m, size=n)
    z0 = rng.uniform(*scene.hole_distance_m, size=n)
    y0 = rng.uniform(0.1, scene.canopy_height_m - 0.1, size=n) - size_y / 2
    drawn = np.stack([side, z0, z0 + size_z, y0, y0 + size_y], axis=1)
    given = np.asarray(scene.hole_boxes, dtype=np.float64).reshape(-1, 5)
    return np.concatenate([drawn, given])


def render(
    scene: RowScene, intr: Intrinsics, seed: int | np.random.Generator | None = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(depth H x W uint16 mm, rgb H x W x 3 uint8) of ``scene`` seen with ``intr``."""
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    dx, dy, dz = _rays(scene, intr)
    ex, ey = scene.lateral_offset_m, scene.camera_height_m
    inf = np.float32(np.inf)

    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # rays along a wall
        t_ground = np.where(dy < 0, ey / -dy, inf)
        t_wall = np.full(dx.shape, inf, dtype=np.float32)
        kind = np.zeros(dx.shape, dtype=np.uint8)  # 0 sky 1 ground 2 canopy 3 far canopy 4 box
        holes = _holes(scene, rng)
        sign = np.sign(dx)
        for k in (1, 0):  # the outer row first, so the inner one overwrites it
            face = (k + 0.5) * scene.row_spacing_m - scene.canopy_thickness_m / 2
            t = (sign * face - ex) / dx
            y, z = ey + t * dy, t * dz
            hit = (t > 0) & (y >= 0) & (y <= scene.canopy_height_m) & (z <= scene.row_end_m)
            if scene.canopy_bottom_m > 0:
                trunk = np.mod(z, scene.trunk_spacing_m) < scene.trunk_width_m
                hit &= (y >= scene.canopy_bottom_m) | trunk
            if k == 0:
                for side, z0, z1, y0, y1 in holes:
                    hit &= ~((sign == side) & (z >= z0) & (z <= z1) & (y >= y0) & (y <= y1))
            t_wall = np.where(hit, t, t_wall)
            kind = np.where(hit, 2 + k, kind).astype(np.uint8)
        if ey > scene.canopy_height_m:
            # Looking down on a low canopy: the slabs' tops, nearer than anything behind them.
            t = np.where(dy < 0, (scene.canopy_height_m - ey) / dy, inf)
            x, z = np.abs(ex + t * dx), t * dz
            for k in (0, 1):
                face = (k + 0.5) * scene.row_spacing_m - scene.canopy_thickness_m / 2
                hit = (x >= face) & (x <= face + scene.canopy_thickness_m) & (z <= scene.row_end_m)
                hit &= t < t_wall
                t_wall = np.where(hit, t, t_wall)
                kind = np.where(hit, 2 + k, kind).astype(np.uint8)
    t_hit = np.minimum(t_ground, t_wall)
    kind = np.where(t_ground < t_wall, 1, kind).astype(np.uint8)
    if scene.obstacle_m is not None:
        ox, oz, ow, oh = scene.obstacle_m
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(dz > 0, oz / dz, inf)
            x, y = ex + t * dx, ey + t * dy
        hit = (np.abs(x - ox) <= ow / 2) & (y >= 0) & (y <= oh) & (t < t_hit)
        t_hit = np.where(hit, t, t_hit)
        kind = np.where(hit, 4, kind).astype(np.uint8)

    depth_m = t_hit.copy()
    sky = ~np.isfinite(t_hit)
    beyond = ~sky & (t_hit > scene.range_m)  # out of range is decided on the true depth
    if scene.noise_k > 0:
        inside = ~sky & ~beyond
        noise = rng.standard_normal(depth_m.shape).astype(np.float32)
        depth_m[inside] += scene.noise_k * depth_m[inside] ** 2 * noise[inside]
        beyond |= inside & (depth_m > scene.range_m)
    far_value = scene.range_m
    depth_m[sky] = far_value if scene.sky == "far" else 0.0
    depth_m[beyond] = far_value if scene.beyond == "far" else 0.0
    depth_m[~sky & ~beyond & (depth_m < MIN_RANGE_M)] = 0.0
    depth = np.rint(np.clip(depth_m, 0.0, 65.535) * 1000.0).astype(np.uint16)

    if scene.invalid_fraction > 0:
        depth[rng.random(depth.shape) < scene.invalid_fraction] = 0
    if scene.speckle_fraction > 0:
        hit = rng.random(depth.shape) < scene.speckle_fraction
        low, high = MIN_RANGE_M * 1000.0, scene.range_m * 1000.0
        depth[hit] = rng.uniform(low, high, size=int(hit.sum())).astype(np.uint16)
    if scene.washout > 0:
        centre = None
        if scene.washout_at == "row_end":
            row = intr.cy - intr.fy * math.tan(math.radians(scene.pitch_deg))
            centre = (row, vanishing_column(scene, intr))
        washed = _washout_mask(depth.shape, scene.washout, rng, centre)
        if scene.washout_keep > 0:
            washed &= rng.random(depth.shape) >= scene.washout_keep
        depth[washed] = 0
    return depth, _colour(kind, t_hit, rng)


def _washout_mask(
    shape: tuple[int, int],
    fraction: float,
    rng: np.random.Generator,
    centre: tuple[float, float] | None = None,
) -> np.ndarray:
    """Smooth blobs covering ``fraction`` of the frame, like sunlit patches (centred within
    +-10 % of the height and +-15 % of the width of ``centre`` (row, column) when given)."""
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    field = np.zeros(shape, dtype=np.float32)
    for _ in range(6):
        cy, cx = rng.uniform(0, h), rng.uniform(0, w)
        if centre is not None:
            cy = centre[0] + rng.uniform(-0.1, 0.1) * h
            cx = centre[1] + rng.uniform(-0.15, 0.15) * w
        r = rng.uniform(0.2, 0.5) * max(h, w)
        field += np.exp(-((yy - cy) ** 2 + (xx - cx) ** 2) / (2 * r * r))
    return field >= np.quantile(field, 1.0 - fraction)


def _colour(kind: np.ndarray, t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    palette = np.stack([SKY_RGB, GROUND_RGB, CANOPY_RGB, FAR_CANOPY_RGB, OBSTACLE_RGB])
    rgb = palette[kind]
    # Haze: far surfaces fade towards the sky colour; texture keeps the CNN honest.
    haze = np.where(np.isfinite(t), 1.0 - np.exp(-np.nan_to_num(t, posinf=1e3) / 25.0), 0.0)
    rgb = rgb + (SKY_RGB - rgb) * haze[..., None].astype(np.float32)
    rgb += rng.normal(0.0, 8.0, size=rgb.shape).astype(np.float32)
    return np.clip(rgb, 0, 255).astype(np.uint8)


def corridor_frame(
    shape: tuple[int, int],
    rects: list[tuple[int, int, int, int]],
    far_mm: int = 7000,
    ring_mm: int = 3400,
    ring_px: int = 8,
    near_mm: int = 1500,
) -> np.ndarray:
    """A hand-made depth frame: far rectangles (x, y, w, h) framed by a ``ring_px`` band at
    ``ring_mm`` (just nearer than half of ``far_mm``, like a lane's depth growing towards its
    end) on a ``near_mm`` background. Every expected value can be worked out by hand."""
    depth = np.full(shape, near_mm, dtype=np.uint16)
    for x, y, w, h in rects:
        y0, x0 = max(0, y - ring_px), max(0, x - ring_px)
        depth[y0 : y + h + ring_px, x0 : x + w + ring_px] = ring_mm
    for x, y, w, h in rects:
        depth[y : y + h, x : x + w] = far_mm
    return depth
