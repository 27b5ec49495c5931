"""Mount self-calibration: the camera's height, pitch and roll from the ground in the depth frame.

The obstacle check and the lane term turn depth into heights above the ground with the mount
(``camera.mount``); a camera that sits 10 cm lower or looks 5 deg further down than
configured reads the ground 0.7 m ahead as an obstacle, one that sits higher hides low boxes.
The ground itself says where the camera is:

1. On a sparse grid (every ``grid_px``-th row and column) of the lower image, the valid
   readings between ``min_range_m`` and ``max_range_m`` are back-projected (camera frame:
   x right, y down, z forward; p = z ((u - cx) / fx, (v - cy) / fy, 1)).
2. Points that no mount near the configured one could put on the ground (further from its
   ground plane than :data:`BAND_M` (0.25 m) + |p| sin(``max_angle_error_deg``)) are
   dropped: canopy, posts, the row end.
3. RANSAC: ``hypotheses`` planes through three points each; those whose tilt or height are
   implausible (beyond ``max_angle_error_deg`` / the band from the configured mount, or not
   below the camera) are discarded, the one with most points within ``inlier_m`` wins (it
   must hold ``min_inlier_fraction`` of the candidates: a plane that only grazes the ground
   is not it), and it is refined by least squares (the normal is the smallest principal axis
   of its inliers).
   Without a ground in that band, steps 2-3 run again in bands centred 0.5 m, 1.0 m ...
   above and below it, out to ``max_height_error_m`` (0.8 m) from the configured height: a
   camera mounted at 0.3-1.2 m is found from the 0.45 m default. The lowest plane found is
   the ground (nothing solid is seen below it; canopy and box tops are level planes above it).
4. The plane n . p + h = 0 with unit n pointing up gives the mount: height h; with the
   obstacle check's convention (height above ground = h + z sin(pitch) - y_level cos(pitch),
   y_level = x sin(roll) + y cos(roll)) the up vector in the camera frame is
   (-sin(roll) cos(pitch), -cos(roll) cos(pitch), sin(pitch)), so pitch = asin(n_z) and
   roll = atan2(-n_x, -n_y).
5. Accepted fits are tracked with an exponential filter (weight ``alpha`` for the newest; the
   first accepted fit is taken as it is). The planner uses the filtered mount only when it
   differs from the one in use by more than ``update_height_m`` / ``update_angle_deg``: each
   change recomputes the obstacle check's per-pixel depth limits, and a mount that agrees
   with the configured one leaves the planner exactly as configured.

The fit runs on the first frame after a reset and then every ``every_n_frames``-th frame, so
it costs a few microseconds per frame on average (a fit is ~0.1-0.3 ms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from vinenav.core.camera import CameraMount, Intrinsics, MountEstimateConfig, scaled
from vinenav.core.types import MountState

#: Half-width of the height band one RANSAC pass searches (the candidate points and the
#: planes within it of the height tried): the configured height first, then bands this far
#: apart out to ``max_height_error_m``. Wider, the canopy and posts crowd the ground out of
#: the random samples.
BAND_M = 0.25
#: RANSAC samples per band searched away from the configured height, in ``hypotheses``.
SEARCH_SAMPLES = 4
SEARCH_SEED = 0
#: The lowest plane height a fit may give: ``camera.mount.height_m``'s own lower bound (a plane
#: at or above the camera is no ground).
MIN_HEIGHT_M = 0.05


@dataclass(frozen=True)
class GroundFit:
    """One frame's ground plane as a mount, and how many grid points lay on it."""

    height_m: float
    pitch_deg: float
    roll_deg: float
    inliers: int


def up_vector(mount: CameraMount) -> np.ndarray:
    """The ground's up direction in the camera frame (x right, y down, z forward)."""
    p, r = math.radians(mount.pitch_deg), math.radians(mount.roll_deg)
    return np.array([-math.sin(r) * math.cos(p), -math.cos(r) * math.cos(p), math.sin(p)])


def mount_from_plane(normal: np.ndarray, height_m: float) -> tuple[float, float, float]:
    """(height m, pitch deg, roll deg) of the plane n . p + h = 0 (unit n pointing up)."""
    nx, ny, nz = (float(v) for v in normal)
    pitch = math.degrees(math.asin(min(max(nz, -1.0), 1.0)))
    roll = math.degrees(math.atan2(-nx, -ny))
    return height_m, pitch, roll


@lru_cache(maxsize=16)
def _grid(
    shape: tuple[int, int], intr: Intrinsics, cfg: MountEstimateConfig
) -> tuple[tuple[slice, slice], np.ndarray, np.ndarray]:
    """The sampled rows/columns and each sample's ray (x / z, y / z), once per frame size."""
    rows_px, cols_px = shape
    frame = scaled(intr, cols_px, rows_px)
    step = cfg.grid_px
    top = int(cfg.top_row_fraction * rows_px)
    rows = slice(top + step // 2, rows_px, step)
    cols = slice(step // 2, cols_px, step)
    v = np.arange(rows_px, dtype=np.float64)[rows]
    u = np.arange(cols_px, dtype=np.float64)[cols]
    kx = np.broadcast_to(((u - frame.cx) / frame.fx)[None, :], (v.size, u.size)).copy()
    ky = np.broadcast_to(((v - frame.cy) / frame.fy)[:, None], (v.size, u.size)).copy()
    for a in (kx, ky):
        a.setflags(write=False)
    return (rows, cols), kx, ky


def fit_ground(
    depth_mm: np.ndarray,
    intr: Intrinsics,
    prior: CameraMount,
    cfg: MountEstimateConfig,
    rng: np.random.Generator,
) -> GroundFit | str:
    """The ground plane of one uint16 mm frame as a mount, or why there is none.

    First near the configured height (within :data:`BAND_M`); if no ground is found there,
    in bands ``BAND_M`` apart out to ``max_height_error_m`` from it, the lowest plane found
    being the ground (nothing solid is seen below the ground; canopy tops and box tops are
    level planes above it)."""
    pts = _points(depth_mm, intr, cfg)
    first = _fit_band(pts, prior, prior.height_m, cfg, rng, cfg.hypotheses)
    if not isinstance(first, str):
        return first
    steps = math.ceil(cfg.max_height_error_m / BAND_M - 1e-9) - 1
    # Its own samples: ``rng`` draws for the configured band only, so that frames whose ground
    # lies there give the fits they always gave.
    search_rng = np.random.default_rng(SEARCH_SEED)
    found: list[GroundFit] = []
    for k in range(1, steps + 1):
        for centre in (prior.height_m + 2 * k * BAND_M, prior.height_m - 2 * k * BAND_M):
            if centre + BAND_M > MIN_HEIGHT_M:
                # Away from the configured height the band holds more canopy than ground:
                # more samples, so that some draw three ground points.
                fit = _fit_band(
                    pts, prior, centre, cfg, search_rng, SEARCH_SAMPLES * cfg.hypotheses
                )
                if not isinstance(fit, str):
                    found.append(fit)
    if found:
        return max(found, key=lambda f: f.height_m)
    return first


def _points(depth_mm: np.ndarray, intr: Intrinsics, cfg: MountEstimateConfig) -> np.ndarray:
    """The grid's valid readings in range, back-projected (N x 3, camera frame)."""
    shape = (int(depth_mm.shape[0]), int(depth_mm.shape[1]))
    (rows, cols), kx, ky = _grid(shape, intr, cfg)
    z = depth_mm[rows, cols].astype(np.float64) * 1e-3
    ok = (z >= cfg.min_range_m) & (z <= cfg.max_range_m)
    z = z[ok]
    pts = np.empty((z.size, 3))
    pts[:, 0], pts[:, 1], pts[:, 2] = kx[ok] * z, ky[ok] * z, z
    return pts


def _fit_band(
    pts: np.ndarray,
    prior: CameraMount,
    centre_m: float,
    cfg: MountEstimateConfig,
    rng: np.random.Generator,
    hypotheses: int,
) -> GroundFit | str:
    """The ground plane among ``pts`` within :data:`BAND_M` of the prior's tilt at height
    ``centre_m`` (and within the plausibility gates of the configured mount)."""
    up0, h0 = up_vector(prior), prior.height_m
    sin_max = math.sin(math.radians(cfg.max_angle_error_deg))
    # No mount near this height puts these on the ground: canopy, posts, the row end.
    room = BAND_M + cfg.inlier_m + np.sqrt(np.square(pts).sum(axis=1)) * sin_max
    pts = pts[np.abs(pts @ up0 + centre_m) <= room]
    n = pts.shape[0]
    if n < cfg.min_points:
        return f"{n} ground points, fewer than {cfg.min_points}"
    idx = rng.integers(0, n, size=(hypotheses, 3))
    a = pts[idx[:, 0]]
    e1, e2 = pts[idx[:, 1]] - a, pts[idx[:, 2]] - a
    normals = np.empty_like(a)  # e1 x e2, written out: np.cross costs more than the rest
    normals[:, 0] = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
    normals[:, 1] = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
    normals[:, 2] = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    along = normals @ up0
    length = np.sqrt(np.square(normals).sum(axis=1)) * np.where(along < 0, -1.0, 1.0)
    good = np.abs(length) > 1e-9
    normals = normals[good] / length[good, None]  # unit, pointing up
    heights = -(normals * a[good]).sum(axis=1)
    cos_max = math.cos(math.radians(cfg.max_angle_error_deg))
    # Below the camera (a mount's own lower bound), near this band, within the gates.
    plausible = (
        (normals @ up0 >= cos_max)
        & (np.abs(heights - centre_m) <= BAND_M)
        & (np.abs(heights - h0) <= cfg.max_height_error_m)
        & (heights > MIN_HEIGHT_M)
    )
    if not np.any(plausible):
        return "no plausible ground plane"
    normals, heights = normals[plausible], heights[plausible]
    counts = np.count_nonzero(np.abs(pts @ normals.T + heights) < cfg.inlier_m, axis=0)
    best = int(np.argmax(counts))
    inliers = pts[np.abs(pts @ normals[best] + heights[best]) < cfg.inlier_m]
    if inliers.shape[0] < cfg.min_points:
        return f"{inliers.shape[0]} points on the ground plane, fewer than {cfg.min_points}"
    if inliers.shape[0] < cfg.min_inlier_fraction * n:
        # A plane through a corner of the ground, the true one lying in another band.
        return f"only {inliers.shape[0]} of {n} candidate points on the best plausible plane"
    # Least squares: the normal is the inliers' direction of least spread.
    centre = inliers.mean(axis=0)
    rel = inliers - centre
    _, vectors = np.linalg.eigh(rel.T @ rel)
    normal = vectors[:, 0]
    if normal @ up0 < 0:
        normal = -normal
    height = -float(normal @ centre)
    if (
        normal @ up0 < cos_max
        or abs(height - centre_m) > BAND_M
        or abs(height - h0) > cfg.max_height_error_m
        or height <= MIN_HEIGHT_M
    ):
        return "refined ground plane implausible"
    h, pitch, roll = mount_from_plane(normal, height)
    return GroundFit(h, pitch, roll, int(inliers.shape[0]))


class MountTracker:
    """The planner's mount: the configured one until the ground says otherwise."""

    def __init__(self, prior: CameraMount, cfg: MountEstimateConfig) -> None:
        self.prior, self.cfg = prior, cfg
        self.reset()

    def reset(self) -> None:
        """Back to the configured mount (the same frames then give the same estimates)."""
        self.mount = self.prior
        self._filtered: tuple[float, float, float] | None = None
        self._frames = 0
        self.fits = 0
        self.rejected = 0
        self.last_problem = ""
        self._rng = np.random.default_rng(0)
        self._state: MountState | None = None

    def update(self, depth_mm: np.ndarray, intr: Intrinsics) -> CameraMount:
        """Fit on this frame if it is a fitting frame; the mount to use for it."""
        if not self.cfg.enabled:
            return self.mount
        due = self._frames % self.cfg.every_n_frames == 0
        self._frames += 1
        if not due:
            return self.mount
        self._state = None  # the counts (and maybe the mount) change
        fit = fit_ground(depth_mm, intr, self.prior, self.cfg, self._rng)
        if isinstance(fit, str):
            self.rejected += 1
            self.last_problem = fit
            return self.mount
        self.fits += 1
        self.last_problem = ""
        if self._filtered is None:
            h, p, r = fit.height_m, fit.pitch_deg, fit.roll_deg
        else:
            k, (h0, p0, r0) = self.cfg.alpha, self._filtered
            h = h0 + k * (fit.height_m - h0)
            p = p0 + k * (fit.pitch_deg - p0)
            r = r0 + k * (fit.roll_deg - r0)
        self._filtered = (h, p, r)
        m = self.mount
        if (
            abs(h - m.height_m) > self.cfg.update_height_m
            or abs(p - m.pitch_deg) > self.cfg.update_angle_deg
            or abs(r - m.roll_deg) > self.cfg.update_angle_deg
        ):
            # Rounded (mm, 0.01 deg): the obstacle check caches its limits per mount.
            self.mount = replace(
                self.prior,
                height_m=round(h, 3),
                pitch_deg=round(p, 2),
                roll_deg=round(r, 2),
            )
        return self.mount

    @property
    def state(self) -> MountState:
        """The mount in use and the fits so far (one object until the next fit: the planner
        hands it out with every command)."""
        if self._state is None:
            self._state = self._make_state()
        return self._state

    def _make_state(self) -> MountState:
        m = self.mount
        return MountState(
            height_m=m.height_m,
            pitch_deg=m.pitch_deg,
            roll_deg=m.roll_deg,
            estimated=m != self.prior,
            fits=self.fits,
            rejected=self.rejected,
            seen=self._filtered,
        )
