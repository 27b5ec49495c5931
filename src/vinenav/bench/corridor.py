"""An independent vineyard-corridor depth generator: an analytic ray caster in numpy, with truth.

Nothing here comes from the MuJoCo simulator (:mod:`vinenav.sim`) or the project's own scene
generator (:mod:`vinenav.synthetic.scenes`, which the detector was tuned on): the only import
from vinenav is the pinhole model :class:`~vinenav.core.camera.Intrinsics`. That keeps the
geometry benchmark (:mod:`vinenav.bench.geometry`) a proxy the detector was never fitted to.

World (REP 103): x along the row from the camera's foot, y left, z up; the lane centre line is
y = 0. The ground is flat up to ``grade_start_m`` and then rises ``grade`` metres per metre.
Everything standing on the ground (canopy, trunks, weeds, obstacles, what stands at the row
end) follows it: in the ground-following frame z' = z - G(x) every solid is an axis-aligned box,
and a camera ray is a straight line on each side of the grade change. So each pixel's depth is
the nearest of a few dozen analytic ray-box intersections (slab method), exact to float64.

Camera: at (0, ``offset_m``, ``height_m``); turned ``yaw_deg`` left, ``pitch_deg`` up,
``roll_deg`` right side down (applied in that order: yaw, then pitch, then roll about the
optical axis). Pixel (u, v) (OpenCV: pixel centres at integers) looks along
((u - cx) / fx, (v - cy) / fy, 1) in the optical frame; its depth is that ray's z.

Ground truth (:func:`truth`), in the same pixel coordinates:

- ``row_end_u``: the column of the lane's far end, the point (L, 0, G(L) + height) on the lane
  centre line at the row end, at the camera's height above the ground there (the height only
  matters through the roll, a few pixels). A centred, level camera puts it at cx; turned left by
  y it moves right by fx tan(y).
- ``opening_u``: the columns of the two canopy walls' inner faces at the row end (same height):
  the gap the row end is seen through. ``target_u`` is the interval a window centre is judged
  against: [row_end_u, row_end_u] when the opening lies inside the image, else the interval
  from row_end_u to the centre of the opening's visible part (a detector can only centre on
  what it sees). The error of a window is its centre's distance to that interval.
- ``washed``: the frame is washed out by sunlight (``washout == "full"``: only fragments of
  depth survive); the planner must give no window. A ``"partial"`` washout keeps the row end's
  columns readable by construction and is judged like a normal frame.
- ``obstacle``: a person or a box in the camera's path, with its near face's distance along the
  heading (``distance_m``) and (from :func:`render`) the pixels that see it; None when there is
  none.
- ``path_clear_m``: how far along the heading the robot's path (0.3 m either side) is free of
  canopy and trunks (drawn scenes keep it beyond 1 m).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import cv2
import numpy as np

from vinenav.core.camera import Intrinsics

END_KINDS = ("open", "trees", "building", "vehicle")
SKY_KINDS = ("invalid", "far")
WASHOUT_KINDS = ("none", "partial", "full")
OBSTACLE_KINDS = ("none", "person", "box")

#: Canopy rows modelled on each side of the lane (the lane's own walls and the next ones).
ROWS_PER_SIDE = 3
#: The rows and the lane start this far behind the camera.
BEHIND_M = 3.0
#: Trunks: square posts this wide under the canopy.
TRUNK_M = 0.10
#: The robot's path: a strip this wide either side of the camera's heading; anything in it
#: higher than PATH_CLEARANCE_M (and lower than the camera) blocks it.
PATH_HALF_WIDTH_M = 0.30
PATH_CLEARANCE_M = 0.15
#: Drawn scenes keep the canopy at least this far ahead in the path (a robot already about to
#: run into the canopy is not a row-following frame).
CLEAR_AHEAD_M = 1.0
#: D435i stereo baseline: the invalid "shadow" left of a near object's edge is baseline x fx x
#: (1/z_near - 1/z_far) pixels wide (the depth is registered to the left imager).
BASELINE_M = 0.050
MIN_DEPTH_M = 0.10


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in the ground-following frame (x, y, height above the ground)."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


@dataclass(frozen=True)
class Corridor:
    """One scene: camera pose, rows, ground, what ends the row, obstacle, sensor effects."""

    # camera
    height_m: float = 0.6
    pitch_deg: float = 0.0
    roll_deg: float = 0.0
    yaw_deg: float = 0.0
    offset_m: float = 0.0
    # rows
    row_length_m: float = 40.0
    spacing_m: float = 2.5
    canopy_top_m: float = 1.8
    canopy_bottom_m: float = 0.5
    canopy_thickness_m: float = 0.5
    trunk_spacing_m: float = 1.2
    trunk_phase_m: float = 0.0
    holes: tuple[Box, ...] = ()
    weeds: tuple[Box, ...] = ()
    # ground
    grade_start_m: float = 10.0
    grade: float = 0.0
    # the row end
    end: str = "open"
    end_distance_m: float = 10.0
    end_lateral_m: float = 0.0
    end_size_m: tuple[float, float] = (20.0, 6.0)  # width across the row, height
    sky: str = "invalid"
    # an obstacle in the camera's path: the near face's distance along the heading, the centre's
    # offset across it (left +), and its (depth, width, height)
    obstacle: str = "none"
    obstacle_distance_m: float = 1.0
    obstacle_lateral_m: float = 0.0
    obstacle_size_m: tuple[float, float, float] = (0.3, 0.5, 1.7)
    # sensor
    range_m: float = 10.0
    noise_k: float = 0.005
    speckle: float = 0.0
    flying: float = 0.0
    band_left_px: int = 0
    bands: tuple[tuple[int, int], ...] = ()
    shadow: bool = False
    washout: str = "none"
    washout_share: float = 0.0
    washout_far_only: bool = False
    seed: int = 0

    def __post_init__(self) -> None:
        for name, value, kinds in (
            ("end", self.end, END_KINDS),
            ("sky", self.sky, SKY_KINDS),
            ("washout", self.washout, WASHOUT_KINDS),
            ("obstacle", self.obstacle, OBSTACLE_KINDS),
        ):
            if value not in kinds:
                raise ValueError(f"{name} {value!r} is not one of {kinds}")
        if self.canopy_thickness_m >= self.spacing_m:
            raise ValueError("the canopy is thicker than the row spacing")
        if abs(self.offset_m) >= self.free_half_m:
            raise ValueError(f"offset {self.offset_m} m puts the camera in the canopy")
        if self.grade_start_m <= 0:
            raise ValueError("the grade must start ahead of the camera")

    @property
    def free_half_m(self) -> float:
        """Half the free lane width between the canopy walls' inner faces."""
        return (self.spacing_m - self.canopy_thickness_m) / 2.0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


# ---------------------------------------------------------------------------------------------
# Geometry


def rotation(scene: Corridor) -> np.ndarray:
    """Camera body (forward, left, up) to world: yaw about z, then pitch up, then roll."""
    y, p, r = (math.radians(a) for a in (scene.yaw_deg, scene.pitch_deg, scene.roll_deg))
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    # Looking up is a negative rotation about the left axis (REP 103: +pitch is nose down).
    ry = np.array([[math.cos(p), 0, -math.sin(p)], [0, 1, 0], [math.sin(p), 0, math.cos(p)]])
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    return rz @ ry @ rx


def ground_m(scene: Corridor, x: np.ndarray | float) -> np.ndarray:
    """Ground height G(x)."""
    return scene.grade * np.maximum(0.0, np.asarray(x, dtype=np.float64) - scene.grade_start_m)


def camera_m(scene: Corridor) -> np.ndarray:
    return np.array([0.0, scene.offset_m, scene.height_m])


def project(scene: Corridor, intr: Intrinsics, points: np.ndarray) -> np.ndarray:
    """World points (N x 3) to (u, v, depth) (N x 3); pixel centres at integers."""
    body = (np.asarray(points, dtype=np.float64) - camera_m(scene)) @ rotation(scene)
    z = body[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = intr.cx + intr.fx * (-body[:, 1]) / z
        v = intr.cy + intr.fy * (-body[:, 2]) / z
    return np.stack([u, v, z], axis=1)


def rays(scene: Corridor, intr: Intrinsics) -> np.ndarray:
    """3 x H x W world directions, scaled so that the optical-axis component is 1."""
    kx = (np.arange(intr.width, dtype=np.float64) - intr.cx) / intr.fx
    ky = (np.arange(intr.height, dtype=np.float64) - intr.cy) / intr.fy
    body = np.empty((3, intr.height, intr.width))
    body[0] = 1.0
    body[1] = -kx[None, :]
    body[2] = -ky[:, None]
    return np.einsum("ij,jhw->ihw", rotation(scene), body)


def _boxes(scene: Corridor) -> tuple[list[tuple[Box, list[Box]]], list[Box], list[Box]]:
    """(canopy walls with the holes cut into each, trunk slabs, plain solids)."""
    s, half_t, length = scene.spacing_m, scene.canopy_thickness_m / 2.0, scene.row_length_m
    walls: list[tuple[Box, list[Box]]] = []
    trunks: list[Box] = []
    for k in range(-ROWS_PER_SIDE, ROWS_PER_SIDE):
        yc = (k + 0.5) * s
        wall = Box(
            (-BEHIND_M, yc - half_t, scene.canopy_bottom_m),
            (length, yc + half_t, scene.canopy_top_m),
        )
        cut = [h for h in scene.holes if h.lo[1] < wall.hi[1] and h.hi[1] > wall.lo[1]]
        walls.append((wall, sorted(cut, key=lambda h: h.lo[0])))
        if scene.canopy_bottom_m > 0:
            w = TRUNK_M / 2.0
            trunks.append(Box((-BEHIND_M, yc - w, 0.0), (length, yc + w, scene.canopy_bottom_m)))
    solids = list(scene.weeds)
    xe = length + scene.end_distance_m
    yc, (width, height) = scene.end_lateral_m, scene.end_size_m
    if scene.end == "building":
        solids.append(Box((xe, yc - width / 2, 0.0), (xe + 12.0, yc + width / 2, height)))
    elif scene.end == "vehicle":
        solids.append(Box((xe, yc - width / 2, 0.35), (xe + 2.0, yc + width / 2, height * 0.6)))
        solids.append(
            Box((xe + 0.3, yc - width / 4, height * 0.6), (xe + 1.7, yc + width / 4, height))
        )
    obstacle = obstacle_box(scene)
    if obstacle is not None:
        solids.append(obstacle)
    return walls, trunks, solids


def obstacle_box(scene: Corridor) -> Box | None:
    """The obstacle's box: near face ``obstacle_distance_m`` ahead along the heading."""
    if scene.obstacle == "none":
        return None
    depth, width, height = scene.obstacle_size_m
    yaw = math.radians(scene.yaw_deg)
    fwd = np.array([math.cos(yaw), math.sin(yaw)])
    left = np.array([-math.sin(yaw), math.cos(yaw)])
    # An axis-aligned box whose nearest corner along the heading is at the given distance.
    reach = (depth * abs(fwd[0]) + width * abs(fwd[1])) / 2.0
    centre = np.array([0.0, scene.offset_m]) + fwd * (scene.obstacle_distance_m + reach)
    centre += left * scene.obstacle_lateral_m
    return Box(
        (centre[0] - depth / 2, centre[1] - width / 2, 0.0),
        (centre[0] + depth / 2, centre[1] + width / 2, height),
    )


def path_clear_m(scene: Corridor, reach_m: float = 3.0, with_obstacle: bool = False) -> float:
    """Distance along the heading to the first canopy, trunk (or, ``with_obstacle``, the
    obstacle) in the robot's path, up to ``reach_m`` (inf when clear that far). Holes are
    ignored: a gap does not make a canopy passable."""
    walls, trunks, _ = _boxes(dataclasses.replace(scene, obstacle="none"))
    boxes = [w for w, _ in walls] + trunks
    box = obstacle_box(scene)
    if with_obstacle and box is not None:
        boxes.append(box)
    boxes = [b for b in boxes if b.hi[2] > PATH_CLEARANCE_M and b.lo[2] < scene.height_m]
    yaw = math.radians(scene.yaw_deg)
    f = np.arange(0.0, reach_m, 0.01)[:, None]
    lat = np.linspace(-PATH_HALF_WIDTH_M, PATH_HALF_WIDTH_M, 13)[None, :]
    x = f * math.cos(yaw) - lat * math.sin(yaw)
    y = scene.offset_m + f * math.sin(yaw) + lat * math.cos(yaw)
    hit = np.zeros(x.shape, bool)
    for b in boxes:
        hit |= (x >= b.lo[0]) & (x <= b.hi[0]) & (y >= b.lo[1]) & (y <= b.hi[1])
    rows = np.flatnonzero(hit.any(axis=1))
    return float(f[rows[0], 0]) if rows.size else math.inf


# ---------------------------------------------------------------------------------------------
# The ray caster. Pixels are flat (row-major); a primitive is intersected only with the rays
# that can still reach it (an index array, sorted), which keeps a frame to a few hundred ms.


@dataclass
class _Segment:
    """A straight piece of every ray in the ground-following frame, t in [t0, t1]."""

    origin: np.ndarray  # 3
    direction: np.ndarray  # 3 x N
    inv: np.ndarray  # 3 x N: 1 / direction (zero components nudged, never inf)
    t0: np.ndarray | float
    t1: np.ndarray | float


def _at(value: np.ndarray | float, idx: np.ndarray) -> np.ndarray | float:
    return value[idx] if isinstance(value, np.ndarray) else value


class _Caster:
    def __init__(self, scene: Corridor, intr: Intrinsics) -> None:
        self.scene, self.intr = scene, intr
        d = rays(scene, intr).reshape(3, -1)
        self.best = np.full(d.shape[1], np.inf)
        self.all = np.arange(d.shape[1])
        o = camera_m(scene)
        x0, g = scene.grade_start_m, scene.grade
        if g == 0.0:
            self.segments = [self._segment(o, d, 0.0, np.inf)]
            return
        t_kink = x0 / np.maximum(d[0], 1e-12)  # every ray runs forward (dx > 0)
        beyond = d.copy()
        beyond[2] = d[2] - g * d[0]
        self.segments = [
            self._segment(o, d, 0.0, t_kink),
            self._segment(o + np.array([0.0, 0.0, g * x0]), beyond, t_kink, np.inf),
        ]

    @staticmethod
    def _segment(o: np.ndarray, d: np.ndarray, t0: Any, t1: Any) -> _Segment:
        safe = np.where(np.abs(d) < 1e-12, 1e-12, d)
        return _Segment(o, d, 1.0 / safe, t0, t1)

    def rect(self, box: Box) -> tuple[int, int, int, int] | None:
        """(r0, r1, c0, c1) of the image a box can cover; None when it reaches behind the
        camera (then every pixel may see it)."""
        xs = [box.lo[0], box.hi[0]]
        if box.lo[0] < self.scene.grade_start_m < box.hi[0]:
            xs.append(self.scene.grade_start_m)
        pts = np.array([[x, y, z] for x in xs for y in (box.lo[1], box.hi[1]) for z in (0, 1)])
        base = np.where(pts[:, 2] == 0, box.lo[2], box.hi[2])
        pts[:, 2] = base + ground_m(self.scene, pts[:, 0])
        uvz = project(self.scene, self.intr, pts)
        if np.any(uvz[:, 2] < 0.05):
            return None
        c0 = max(0, int(math.floor(uvz[:, 0].min())) - 1)
        c1 = min(self.intr.width, int(math.ceil(uvz[:, 0].max())) + 2)
        r0 = max(0, int(math.floor(uvz[:, 1].min())) - 1)
        r1 = min(self.intr.height, int(math.ceil(uvz[:, 1].max())) + 2)
        return r0, max(r0, r1), c0, max(c0, c1)

    def within(self, idx: np.ndarray, rect: tuple[int, int, int, int] | None) -> np.ndarray:
        """The pixels of the sorted ``idx`` inside ``rect``."""
        if rect is None:
            return idx
        r0, r1, c0, c1 = rect
        w = self.intr.width
        part = idx[np.searchsorted(idx, r0 * w) : np.searchsorted(idx, r1 * w)]
        cols = part % w
        return part[(cols >= c0) & (cols < c1)]

    def reachable(self, box: Box) -> np.ndarray:
        """Pixels in the box's image rectangle whose ray, so far unblocked, gets as far as the
        box's nearer side across the row (the shear leaves y alone: one test for all pieces)."""
        idx = self.within(self.all, self.rect(box))
        e = self.scene.offset_m
        if box.lo[1] <= e <= box.hi[1]:
            return idx
        side = box.lo[1] if box.lo[1] > e else box.hi[1]
        with np.errstate(divide="ignore"):
            reach = (side - e) * self.segments[0].inv[1][idx]
        return idx[(reach > 0) & (self.best[idx] > reach)]

    @staticmethod
    def slab(seg: _Segment, box: Box, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(entry, exit) ray parameters of the box for the rays ``idx`` (entry > exit: missed)."""
        near = far = None
        for axis in range(3):
            inv = seg.inv[axis][idx]
            a = (box.lo[axis] - seg.origin[axis]) * inv
            b = (box.hi[axis] - seg.origin[axis]) * inv
            lo, hi = np.minimum(a, b), np.maximum(a, b)
            near = lo if near is None else np.maximum(near, lo)
            far = hi if far is None else np.minimum(far, hi)
        assert near is not None and far is not None
        return near, far

    def _keep(self, idx: np.ndarray, t: np.ndarray) -> None:
        self.best[idx] = np.minimum(self.best[idx], t)

    def solid(self, box: Box, holes: Sequence[Box] = ()) -> None:
        """A box, with ``holes`` (boxes through it) carved out."""
        idx = self.reachable(box)
        if idx.size == 0:
            return
        cuts = []
        for hole in holes:
            mine = self.within(idx, self.rect(hole))
            if mine.size:
                cuts.append((hole, np.searchsorted(idx, mine)))
        for seg in self.segments:
            near, far = self.slab(seg, box, idx)
            entry = np.maximum(near, _at(seg.t0, idx))
            stop = np.minimum(far, _at(seg.t1, idx))
            for _ in range(2 if cuts else 0):  # step through each hole the ray is in
                for hole, pos in cuts:
                    hn, hf = self.slab(seg, hole, idx[pos])
                    sub = entry[pos]
                    inside = (sub >= hn) & (sub < hf)
                    entry[pos[inside]] = hf[inside]
            self._keep(idx, np.where(entry <= stop, entry, np.inf))

    def trunks(self, slab_box: Box) -> None:
        """Posts every ``trunk_spacing_m`` inside the thin trunk slab under a canopy row."""
        idx = self.reachable(slab_box)
        if idx.size == 0:
            return
        p, ph = self.scene.trunk_spacing_m, self.scene.trunk_phase_m
        for seg in self.segments:
            near, far = self.slab(seg, slab_box, idx)
            entry = np.maximum(near, _at(seg.t0, idx))
            stop = np.minimum(far, _at(seg.t1, idx))
            dx = seg.direction[0][idx]
            x_in = seg.origin[0] + entry * dx
            start = ph + np.floor((x_in - ph) / p) * p
            t_next = (start + p - seg.origin[0]) / dx  # the next post ahead (dx > 0)
            t = np.where(x_in - start < TRUNK_M, entry, t_next)
            self._keep(idx, np.where(t <= stop, t, np.inf))

    def curtain(self, x: float, y_half: float, top: np.ndarray, y_top: np.ndarray) -> None:
        """A vertical tree line at ``x``, |y - end_lateral| < y_half, up to ``top`` at ``y_top``."""
        yc = self.scene.end_lateral_m
        for seg in self.segments:
            t = (x - seg.origin[0]) * seg.inv[0]
            idx = self.all[(self.best > t) & (t >= seg.t0) & (t <= seg.t1)]
            t = t[idx]
            y = seg.origin[1] + t * seg.direction[1][idx]
            z = seg.origin[2] + t * seg.direction[2][idx]
            ok = (np.abs(y - yc) < y_half) & (z >= 0) & (z <= np.interp(y, y_top, top))
            self._keep(idx, np.where(ok, t, np.inf))

    def ground(self) -> None:
        for seg in self.segments:
            dz = seg.direction[2]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(dz < 0, -seg.origin[2] / dz, np.inf)
            self._keep(self.all, np.where((t >= seg.t0) & (t <= seg.t1), t, np.inf))


def true_depth_m(scene: Corridor, intr: Intrinsics) -> np.ndarray:
    """H x W depth (m) of the nearest surface per pixel; inf where the ray meets only sky."""
    caster = _Caster(scene, intr)
    walls, trunks, solids = _boxes(scene)
    caster.ground()
    for box in solids:  # near things first: the rays they stop need not be tested further
        caster.solid(box)
    e = scene.offset_m
    for wall, holes in sorted(walls, key=lambda w: abs((w[0].lo[1] + w[0].hi[1]) / 2 - e)):
        caster.solid(wall, holes)
    for slab in sorted(trunks, key=lambda b: abs((b.lo[1] + b.hi[1]) / 2 - e)):
        caster.trunks(slab)
    if scene.end == "trees":
        rng = np.random.default_rng(scene.seed + 7)
        width, height = scene.end_size_m
        y_top = np.linspace(-width / 2, width / 2, 200) + scene.end_lateral_m
        # Crowns: the line's height wanders by about a fifth, smoothly along it.
        wobble = np.convolve(rng.normal(0.0, 1.0, 208), np.ones(9) / 3.0, mode="valid")
        top = np.clip(height * (1.0 + 0.2 * wobble[:200]), 1.0, None)
        caster.curtain(scene.row_length_m + scene.end_distance_m, width / 2, top, y_top)
    return caster.best.reshape(intr.height, intr.width)


# ---------------------------------------------------------------------------------------------
# The sensor


def _smooth_field(rng: np.random.Generator, shape: tuple[int, int], cells: int) -> np.ndarray:
    h, w = shape
    coarse = rng.random((max(2, cells * h // w), cells)).astype(np.float32)
    return cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)


def _share_mask(values: np.ndarray, share: float) -> np.ndarray:
    """The ``share`` of pixels with the highest ``values``."""
    if share <= 0:
        return np.zeros(values.shape, bool)
    return values >= np.quantile(values, 1.0 - min(share, 1.0))


def sense(scene: Corridor, intr: Intrinsics, depth_m: np.ndarray) -> np.ndarray:
    """What a D435i-like sensor reads (uint16 mm, 0 = no reading) of the true depth."""
    rng = np.random.default_rng(scene.seed)
    shape = depth_m.shape
    sky = ~np.isfinite(depth_m)
    z = np.where(sky, 0.0, depth_m)
    z = z + rng.normal(0.0, 1.0, shape) * scene.noise_k * z * z
    invalid = (z > scene.range_m) | (z < MIN_DEPTH_M)
    if scene.sky == "far":  # the sky reads as scattered far values, not as nothing
        z = np.where(sky, scene.range_m * rng.uniform(0.85, 1.0, shape), z)
        invalid &= ~sky
    else:
        invalid |= sky
    if scene.shadow:
        invalid |= _stereo_shadow(np.where(sky, np.inf, depth_m), intr.fx)
    if scene.flying > 0:
        fly = rng.random(shape) < scene.flying
        z = np.where(fly, rng.uniform(0.3, scene.range_m, shape), z)
        invalid &= ~fly
    if scene.speckle > 0:
        invalid |= rng.random(shape) < scene.speckle
    if scene.band_left_px > 0:
        invalid[:, : scene.band_left_px] = True
    for r0, r1 in scene.bands:
        invalid[r0:r1] = True
    invalid |= washout_mask(scene, intr, depth_m, rng)
    mm = np.clip(np.rint(z * 1000.0), 0, 65535).astype(np.uint16)
    mm[invalid] = 0
    return mm


def _stereo_shadow(depth_m: np.ndarray, fx: float, max_px: int = 30) -> np.ndarray:
    """Pixels hidden from the right imager: left of each near edge, as wide as the disparity
    step between the background and the edge."""
    left, right = depth_m[:, :-1], depth_m[:, 1:]
    with np.errstate(invalid="ignore", divide="ignore"):
        step = BASELINE_M * fx * (1.0 / right - 1.0 / left)
    width = np.where(left > 1.15 * right, np.minimum(step, max_px), 0.0)
    mask: np.ndarray = np.zeros(depth_m.shape, dtype=bool)
    for k in range(1, max_px + 1):
        hit = width[:, k - 1 :] >= k
        mask[:, : mask.shape[1] - k] |= hit
    return mask


def washout_mask(
    scene: Corridor, intr: Intrinsics, depth_m: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Pixels lost to sunlight. Full: all but fragments (``washout_share`` of the frame survive;
    with ``washout_far_only`` only those farther than 3 m). Partial: ``washout_share`` of the
    frame, away from the row end's columns, mostly lost."""
    shape = depth_m.shape
    if scene.washout == "none":
        return np.zeros(shape, bool)
    field_ = _smooth_field(rng, shape, int(rng.integers(6, 14)))
    if scene.washout == "full":
        keep = _share_mask(field_, scene.washout_share)
        if scene.washout_far_only:
            keep &= ~(depth_m < 3.0)
        return ~keep
    u = float(truth(scene, intr)["row_end_u"])
    cols = np.arange(shape[1])
    spare = np.abs(cols - u) < 60.0
    field_[:, spare] = -1.0
    lost = _share_mask(field_, scene.washout_share) & (field_ >= 0)
    return lost & (rng.random(shape) < 0.9)


def render(scene: Corridor, intr: Intrinsics) -> tuple[np.ndarray, dict[str, Any]]:
    """(uint16 mm depth, ground truth) of one scene; the truth's obstacle also says how many
    pixels see it (``pixels``: a box low and near can lie below the camera's view)."""
    depth = true_depth_m(scene, intr)
    t = truth(scene, intr)
    if t["obstacle"] is not None:
        without = true_depth_m(dataclasses.replace(scene, obstacle="none"), intr)
        t["obstacle"]["pixels"] = int(np.count_nonzero(depth < without - 1e-9))
    return sense(scene, intr, depth), t


# ---------------------------------------------------------------------------------------------
# Ground truth


def truth(scene: Corridor, intr: Intrinsics) -> dict[str, Any]:
    """The scene's ground truth (see the module docstring), JSON-able."""
    length = scene.row_length_m
    eye = float(ground_m(scene, length)) + scene.height_m
    half = scene.free_half_m
    pts = np.array([[length, 0.0, eye], [length, half, eye], [length, -half, eye]])
    (u, v, _), (ul, _, _), (ur, _, _) = project(scene, intr, pts)
    a = float(u)
    left, right = float(min(ul, ur)), float(max(ul, ur))
    vis_lo, vis_hi = max(left, -0.5), min(right, intr.width - 0.5)
    cut = left < -0.5 or right > intr.width - 0.5
    b = (vis_lo + vis_hi) / 2.0 if cut and vis_lo < vis_hi else a
    yaw = math.radians(scene.yaw_deg)
    far = project(scene, intr, np.array([[1e6, 0.0, scene.height_m]]))[0]
    obstacle = None
    box = obstacle_box(scene)
    if box is not None:
        fwd = np.array([math.cos(yaw), math.sin(yaw)])
        corners = np.array([[x, y] for x in (box.lo[0], box.hi[0]) for y in (box.lo[1], box.hi[1])])
        ahead = (corners - np.array([0.0, scene.offset_m])) @ fwd
        obstacle = {
            "kind": scene.obstacle,
            "distance_m": float(ahead.min()),
            "lateral_m": scene.obstacle_lateral_m,
            "height_m": float(box.hi[2]),
        }
    return {
        "row_end_u": a,
        "row_end_v": float(v),
        "opening_u": [left, right],
        "opening_cut": bool(cut),
        "target_u": [min(a, b), max(a, b)],
        "vanishing_u": float(far[0]),
        "row_end_in_range": bool(math.hypot(length, scene.offset_m) <= scene.range_m),
        "washed": scene.washout == "full",
        "path_clear_m": path_clear_m(scene),
        "obstacle": obstacle,
    }


# ---------------------------------------------------------------------------------------------
# Drawing scenes


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def draw(rng: np.random.Generator, seed: int) -> Corridor:
    """A random scene over the benchmark's ranges (see :mod:`vinenav.bench.geometry`)."""
    u = rng.uniform
    spacing = float(u(1.8, 3.5))
    thickness = float(u(0.25, min(0.8, spacing - 1.4)))
    free_half = (spacing - thickness) / 2.0
    offset = float(np.clip(u(-0.5, 0.5), -(free_half - 0.2), free_half - 0.2))
    length = _log_uniform(rng, 5.0, 150.0)
    top = float(u(0.2, 2.5))
    bottom = float(u(0.25, 0.7)) if top >= 1.0 else float(u(0.0, 0.3 * top))
    holes: list[Box] = []
    for k in range(-ROWS_PER_SIDE, ROWS_PER_SIDE):
        yc = (k + 0.5) * spacing
        n = int(rng.integers(0, 10 if k in (-1, 0) else 5))
        for _ in range(n):
            x = float(u(0.0, min(length, 20.0)))
            if rng.random() < 0.25:  # a missing vine: the gap goes through the whole canopy
                z0, z1 = bottom - 0.01, top + 0.01
            else:
                hz = float(u(0.15, 0.8)) * (top - bottom)
                z0 = float(u(bottom, top - hz))
                z1 = z0 + hz
            holes.append(
                Box(
                    (x, yc - thickness / 2 - 0.01, z0),
                    (x + float(u(0.2, 1.5)), yc + thickness / 2 + 0.01, z1),
                )
            )
    weeds: list[Box] = []
    for _ in range(int(rng.integers(0, 25))):
        x = float(u(0.4, min(length, 12.0)))
        y = float(u(-free_half + 0.1, free_half - 0.1))
        size = float(u(0.05, 0.3))
        # Near the camera only low grass: anything taller there would be an obstacle.
        tall = 0.10 if math.hypot(x, y - offset) < 1.5 else 0.35
        weeds.append(Box((x, y - size / 2, 0.0), (x + size, y + size / 2, float(u(0.03, tall)))))
    end = str(rng.choice(END_KINDS))
    end_distance = {"open": 0.0, "trees": u(2, 20), "building": u(3, 25), "vehicle": u(1, 6)}[end]
    end_size = {
        "open": (0.0, 0.0),
        "trees": (120.0, u(4, 12)),
        "building": (u(8, 30), u(3, 10)),
        "vehicle": (u(3, 5), u(2.2, 3.2)),
    }[end]
    yaw = float(u(-25.0, 25.0))
    for _ in range(100):  # redraw the heading while it runs into the canopy right ahead
        probe = Corridor(
            spacing_m=spacing,
            canopy_thickness_m=thickness,
            offset_m=offset,
            yaw_deg=yaw,
            canopy_top_m=top,
            canopy_bottom_m=bottom,
            row_length_m=length,
            height_m=1.2,
        )
        if path_clear_m(probe, CLEAR_AHEAD_M) > CLEAR_AHEAD_M:
            break
        yaw = float(u(-25.0, 25.0))
        offset = float(np.clip(u(-0.5, 0.5), -(free_half - 0.2), free_half - 0.2))
    obstacle = str(rng.choice(OBSTACLE_KINDS, p=[0.76, 0.12, 0.12]))
    o_dist = float(u(0.5, 0.8) if rng.random() < 0.5 else u(0.8, 3.0))
    o_size = (
        (float(u(0.25, 0.35)), float(u(0.4, 0.55)), float(u(1.5, 1.9)))
        if obstacle == "person"
        else (float(u(0.3, 0.6)), float(u(0.3, 0.7)), float(u(0.3, 0.8)))
    )
    o_lat = float(u(-0.1, 0.1))
    if obstacle != "none":  # keep it in the lane: nearer when the heading meets a wall
        room = free_half - o_size[1] / 2 - 0.05
        sin_yaw, cos_yaw = math.sin(math.radians(yaw)), math.cos(math.radians(yaw))
        while abs(offset + sin_yaw * (o_dist + o_size[0]) + cos_yaw * o_lat) > room:
            o_dist -= 0.05
            if o_dist < 0.5:
                obstacle = "none"
                break
    washout = str(rng.choice(WASHOUT_KINDS, p=[0.72, 0.14, 0.14]))
    wash_share = {"none": 0.0, "partial": u(0.1, 0.35), "full": u(0.02, 0.2)}[washout]
    grade = float(u(-0.10, 0.10)) if rng.random() < 0.4 else 0.0
    bands: tuple[tuple[int, int], ...] = ()
    if rng.random() < 0.15:
        r0 = int(rng.integers(0, 460))
        bands = ((r0, r0 + int(rng.integers(5, 30))),)
    return Corridor(
        height_m=float(u(0.3, 1.2)),
        pitch_deg=float(u(-8.0, 8.0)),
        roll_deg=float(u(-5.0, 5.0)),
        yaw_deg=yaw,
        offset_m=offset,
        row_length_m=length,
        spacing_m=spacing,
        canopy_top_m=top,
        canopy_bottom_m=bottom,
        canopy_thickness_m=thickness,
        trunk_spacing_m=float(u(0.9, 2.0)),
        trunk_phase_m=float(u(0.0, 1.0)),
        holes=tuple(holes),
        weeds=tuple(weeds),
        grade_start_m=float(u(2.0, 20.0)),
        grade=grade,
        end=end,
        end_distance_m=float(end_distance),
        end_lateral_m=float(u(-1.5, 1.5)),
        end_size_m=(float(end_size[0]), float(end_size[1])),
        sky=str(rng.choice(SKY_KINDS)),
        obstacle=obstacle,
        obstacle_distance_m=o_dist,
        obstacle_lateral_m=o_lat,
        obstacle_size_m=o_size,
        range_m=float(u(8.0, 12.0)),
        noise_k=float(u(0.003, 0.012)),
        speckle=float(u(0.0, 0.05)),
        flying=float(u(0.0, 0.004)),
        band_left_px=int(rng.integers(20, 80)) if rng.random() < 0.5 else 0,
        bands=bands,
        shadow=bool(rng.random() < 0.7),
        washout=washout,
        washout_share=float(wash_share),
        washout_far_only=bool(rng.random() < 0.5),
        seed=seed,
    )
