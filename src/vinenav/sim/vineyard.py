"""Procedural, seeded vineyards: the geometry, the MJCF scene and the collision shapes.

World frame (REP 103): x along the rows (the rows run from x = 0 to x = length), y to the
left, z up. The robot's lane is centred on the curve ``y = centerline_y(x)``; rows lie at
``centerline_y(x) +- spacing/2``, then every further ``spacing``. Beyond both row ends is an
open headland. A block (``lanes`` > 1) puts further lanes beside the first, every
``spacing`` to the ``side`` (+1 left, -1 right), and bounds both headlands ``headland_m``
beyond the row ends with a post fence. Everything the renderer draws that a robot can hit
is also returned as a 2-D collision shape (circles and boxes), so collisions are checked
analytically and fast.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vinenav.errors import ConfigError

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class VineyardStyle:
    """A vineyard type: ranges from which each generated vineyard draws its values."""

    name: str
    description: str
    row_spacing_m: tuple[float, float] = (2.2, 2.8)
    vine_spacing_m: tuple[float, float] = (0.9, 1.2)
    post_spacing_m: float = 5.0
    trunk_height_m: tuple[float, float] = (0.55, 0.75)
    canopy_top_m: tuple[float, float] = (1.6, 1.9)
    canopy_thickness_m: tuple[float, float] = (0.45, 0.6)
    canopy_drop_m: float = 0.35  # leaves hang this far below the cordon
    leaf_density: float = 36.0  # leaf clusters per metre of row per metre of canopy height
    leaf_size_m: tuple[float, float] = (0.07, 0.14)
    leaf_colors: tuple[RGB, ...] = ((0.16, 0.36, 0.10), (0.22, 0.45, 0.12), (0.12, 0.30, 0.08))
    holes_per_m: float = 0.25
    hole_length_m: tuple[float, float] = (0.3, 0.9)
    undergrowth_per_m: float = 10.0  # weed / grass clumps under the vines, per metre of row
    undergrowth_height_m: tuple[float, float] = (0.3, 0.6)
    canes_per_vine: int = 0  # dormant vines: bare canes instead of leaves
    cane_color: RGB = (0.35, 0.24, 0.14)
    trunk_color: RGB = (0.30, 0.21, 0.13)
    post_color: RGB = (0.45, 0.38, 0.30)
    post_height_m: float = 2.0
    wires: int = 3
    soil: RGB = (0.42, 0.33, 0.24)
    soil_mark: RGB = (0.30, 0.24, 0.17)
    grass_share: float = 0.3  # how much of the ground texture is grass coloured
    grass: RGB = (0.30, 0.42, 0.18)
    sky_top: RGB = (0.35, 0.55, 0.85)
    sky_horizon: RGB = (0.80, 0.87, 0.95)
    curvature_m: tuple[float, float] = (0.0, 0.4)  # amplitude of the row's gentle sine
    slope: tuple[float, float] = (0.0, 0.03)  # rise per metre along the row


PRESETS: dict[str, VineyardStyle] = {
    s.name: s
    for s in (
        VineyardStyle(
            "full_canopy",
            "summer guyot rows with a dense green canopy on brown soil",
        ),
        VineyardStyle(
            "young_leaves",
            "spring: small light-green leaf clusters, many gaps, grassy lane",
            canopy_top_m=(1.2, 1.45),
            canopy_thickness_m=(0.25, 0.35),
            leaf_density=20.0,
            leaf_size_m=(0.05, 0.10),
            canopy_drop_m=0.05,
            leaf_colors=((0.45, 0.62, 0.20), (0.55, 0.70, 0.28), (0.40, 0.58, 0.22)),
            holes_per_m=0.6,
            hole_length_m=(0.3, 0.8),
            undergrowth_per_m=8.0,
            undergrowth_height_m=(0.25, 0.5),
            grass_share=0.7,
            soil=(0.38, 0.34, 0.25),
        ),
        VineyardStyle(
            "dormant",
            "winter: bare trunks and canes, no leaves, wet dark soil, grey sky",
            leaf_density=0.0,
            undergrowth_per_m=1.5,
            undergrowth_height_m=(0.1, 0.3),
            canes_per_vine=7,
            holes_per_m=0.0,
            canopy_top_m=(1.4, 1.7),
            soil=(0.28, 0.22, 0.17),
            soil_mark=(0.20, 0.16, 0.12),
            grass_share=0.1,
            sky_top=(0.55, 0.58, 0.62),
            sky_horizon=(0.78, 0.79, 0.80),
        ),
        VineyardStyle(
            "tall_trellis_red_soil",
            "high trellis (2.3 m) with a dark canopy on red soil, narrow rows",
            row_spacing_m=(2.0, 2.3),
            trunk_height_m=(0.9, 1.1),
            canopy_top_m=(2.1, 2.4),
            canopy_thickness_m=(0.5, 0.7),
            leaf_colors=((0.10, 0.28, 0.09), (0.14, 0.33, 0.10), (0.18, 0.30, 0.07)),
            post_height_m=2.5,
            wires=4,
            soil=(0.55, 0.27, 0.16),
            soil_mark=(0.42, 0.20, 0.12),
            grass_share=0.05,
            post_color=(0.60, 0.60, 0.62),
        ),
        VineyardStyle(
            "sparse_gravel",
            "wide rows of thin, patchy yellow-green canopy on grey gravel, steel posts",
            row_spacing_m=(2.6, 3.0),
            canopy_thickness_m=(0.3, 0.45),
            leaf_density=20.0,
            leaf_colors=((0.40, 0.45, 0.15), (0.33, 0.40, 0.12), (0.48, 0.50, 0.20)),
            holes_per_m=0.45,
            hole_length_m=(0.4, 1.2),
            undergrowth_per_m=0.0,
            soil=(0.55, 0.54, 0.50),
            soil_mark=(0.40, 0.40, 0.38),
            grass_share=0.0,
            post_color=(0.55, 0.57, 0.60),
            sky_top=(0.30, 0.50, 0.80),
        ),
    )
}

DEFAULT_PRESET = "full_canopy"


@dataclass(frozen=True)
class Obstacle:
    """Something in the lane: a standing person (circle) or a box."""

    kind: str  # "person" | "box"
    x: float
    y: float
    size: tuple[float, float, float]  # person: (radius, radius, height); box: half sizes


@dataclass
class Vineyard:
    """One generated vineyard: row geometry, collision shapes and its MJCF scene."""

    style: VineyardStyle
    seed: int
    length_m: float
    spacing_m: float
    rows_per_side: int
    curve_amp_m: float
    curve_period_m: float
    curve_phase: float
    slope: float
    sun_dir: tuple[float, float, float]
    circles: np.ndarray = field(repr=False)  # (N, 3): x, y, radius of trunks, posts, leaves
    circle_kind: np.ndarray = field(repr=False)  # (N,) 0 canopy, 1 trunk, 2 post
    obstacles: tuple[Obstacle, ...] = ()
    xml: str = field(default="", repr=False)
    n_geoms: int = 0
    #: A block: this many lanes side by side, towards ``side`` (+1 left, -1 right).
    lanes: int = 1
    side: int = 1
    #: The headland fences lie this far beyond the row ends (0: open headlands).
    headland_m: float = 0.0

    # --- row geometry -------------------------------------------------------------------
    def centerline_y(self, x: np.ndarray | float) -> np.ndarray | float:
        """Lateral position of the lane centre at ``x`` (0 at x = 0)."""
        k = 2.0 * math.pi / self.curve_period_m
        return self.curve_amp_m * (
            np.sin(k * np.asarray(x) + self.curve_phase) - math.sin(self.curve_phase)
        )

    def centerline_heading(self, x: np.ndarray | float) -> np.ndarray | float:
        """Direction of the lane (rad, REP 103) at ``x``."""
        k = 2.0 * math.pi / self.curve_period_m
        return np.arctan(self.curve_amp_m * k * np.cos(k * np.asarray(x) + self.curve_phase))

    def row_offsets(self) -> list[float]:
        """Lateral offsets of the row centres from the lane centre (left positive)."""
        n = self.rows_per_side
        extra = [self.side * self.spacing_m * (n + i + 0.5) for i in range(self.lanes - 1)]
        return (
            [self.spacing_m * (i + 0.5) for i in range(n)]
            + [-self.spacing_m * (i + 0.5) for i in range(n)]
            + extra
        )

    def lane_offset(self, lane: int) -> float:
        """Lateral offset of lane ``lane``'s centre from the first lane's (left positive)."""
        return self.side * lane * self.spacing_m

    def lane_of(self, x: float, y: float) -> tuple[int, float]:
        """(nearest lane index, signed offset from its centre, left positive); the index may
        lie outside 0 .. lanes - 1 (beside the block)."""
        rel = float(y - self.centerline_y(x)) * self.side
        lane = int(round(rel / self.spacing_m))
        off = (rel - lane * self.spacing_m) * self.side
        return lane, off * math.cos(float(self.centerline_heading(x)))

    def ground_z(self, x: float) -> float:
        return self.slope * x

    def lateral_offset(self, x: float, y: float) -> float:
        """Signed distance (m) of (x, y) from the lane centre, left positive."""
        return float((y - self.centerline_y(x)) * math.cos(float(self.centerline_heading(x))))

    def heading_error(self, x: float, yaw: float) -> float:
        """Robot heading minus lane heading, wrapped to (-pi, pi]."""
        err = yaw - float(self.centerline_heading(x))
        return math.atan2(math.sin(err), math.cos(err))


def _u(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    return float(rng.uniform(lo_hi[0], lo_hi[1]))


def _rgba(c: RGB, a: float = 1.0) -> str:
    return f"{c[0]:.3f} {c[1]:.3f} {c[2]:.3f} {a:g}"


def _jitter(rng: np.random.Generator, c: RGB, amount: float) -> RGB:
    j = rng.uniform(-amount, amount, 3)
    r, g, b = np.clip(np.asarray(c) * (1.0 + j), 0.0, 1.0)
    return (float(r), float(g), float(b))


def generate(
    style: VineyardStyle | str,
    seed: int,
    *,
    length_m: float | None = None,
    rows_per_side: int = 2,
    obstacle: str | None = None,
    obstacle_x: float | None = None,
    obstacle_offset_m: float = 0.1,
    offscreen: tuple[int, int] = (640, 480),
    shadows: bool = False,
    lanes: int = 1,
    side: int = 1,
    headland_m: float = 0.0,
) -> Vineyard:
    """Generate a vineyard of ``style`` from ``seed`` (same seed, same vineyard); ``lanes``
    > 1 a block (see the module docstring; one lane draws the same vineyard as before)."""
    if isinstance(style, str):
        if style not in PRESETS:
            raise ConfigError(f"unknown vineyard preset {style!r} (known: {', '.join(PRESETS)})")
        style = PRESETS[style]
    if obstacle not in (None, "person", "box"):
        raise ConfigError(f"obstacle must be 'person' or 'box', got {obstacle!r}")
    if not 1 <= lanes <= 200:
        raise ConfigError(f"a block has 1-200 lanes, got {lanes}")
    if side not in (1, -1):
        raise ConfigError(f"side must be 1 (left) or -1 (right), got {side}")
    if not (headland_m == 0.0 or 2.0 <= headland_m <= 50.0):
        raise ConfigError(f"headland must be 0 (open) or 2-50 m, got {headland_m}")
    rng = np.random.default_rng(seed)
    length = float(length_m) if length_m is not None else float(rng.uniform(20.0, 30.0))
    if length < 2.0:
        raise ConfigError(f"row length must be at least 2 m, got {length}")
    spacing = _u(rng, style.row_spacing_m)
    amp = _u(rng, style.curvature_m)
    period = float(rng.uniform(2.0, 3.0)) * max(length, 10.0)
    phase = float(rng.uniform(0, 2 * math.pi))
    slope = _u(rng, style.slope)
    az = rng.uniform(0, 2 * math.pi)
    el = rng.uniform(math.radians(25), math.radians(70))
    sun = (-math.cos(el) * math.cos(az), -math.cos(el) * math.sin(az), -math.sin(el))
    vy = Vineyard(
        style=style,
        seed=seed,
        length_m=length,
        spacing_m=spacing,
        rows_per_side=rows_per_side,
        curve_amp_m=amp,
        curve_period_m=period,
        curve_phase=phase,
        slope=slope,
        sun_dir=(float(sun[0]), float(sun[1]), float(sun[2])),
        circles=np.zeros((0, 3)),
        circle_kind=np.zeros(0, dtype=np.int8),
        lanes=lanes,
        side=side,
        headland_m=float(headland_m),
    )
    geoms: list[str] = []
    circles: list[tuple[float, float, float]] = []
    kinds: list[int] = []
    for row, off in enumerate(vy.row_offsets()):
        _add_row(vy, rng, off, row, geoms, circles, kinds)
    if headland_m > 0:
        _add_fences(vy, geoms, circles, kinds)
    obstacles: list[Obstacle] = []
    if obstacle is not None:
        ox = obstacle_x if obstacle_x is not None else float(rng.uniform(0.45, 0.65) * length)
        oy = float(vy.centerline_y(ox)) + float(rng.uniform(-1, 1)) * obstacle_offset_m
        if obstacle == "person":
            size = (0.22, 0.22, float(rng.uniform(1.6, 1.85)))
        else:
            size = (float(rng.uniform(0.2, 0.3)), float(rng.uniform(0.2, 0.35)), 0.3)
        obstacles.append(Obstacle(obstacle, ox, oy, size))
        geoms.append(_obstacle_geom(vy, rng, obstacles[-1]))
    vy.circles = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
    vy.circle_kind = np.asarray(kinds, dtype=np.int8)
    vy.obstacles = tuple(obstacles)
    vy.n_geoms = len(geoms) + 1
    vy.xml = _scene_xml(vy, rng, geoms, offscreen, shadows)
    return vy


def _add_row(
    vy: Vineyard,
    rng: np.random.Generator,
    offset: float,
    row: int,
    geoms: list[str],
    circles: list[tuple[float, float, float]],
    kinds: list[int],
) -> None:
    st = vy.style
    trunk_h = _u(rng, st.trunk_height_m)
    top = _u(rng, st.canopy_top_m)
    thick = _u(rng, st.canopy_thickness_m)
    length = vy.length_m

    def at(x: float) -> tuple[float, float]:
        return x, float(vy.centerline_y(x)) + offset

    # Holes: gaps in the canopy (whole height or its upper or lower part).
    n_holes = rng.poisson(st.holes_per_m * length) if st.holes_per_m > 0 else 0
    holes = [
        (
            float(rng.uniform(0, length)),
            _u(rng, st.hole_length_m) / 2,
            float(rng.choice([0.0, (trunk_h + top) / 2])),
            float(rng.choice([top, (trunk_h + top) / 2 + 0.1])),
        )
        for _ in range(n_holes)
    ]
    # Posts every post_spacing, with wires between them.
    n_posts = max(2, int(round(length / st.post_spacing_m)) + 1)
    post_x = np.linspace(0.0, length, n_posts)
    for x in post_x:
        px, py = at(float(x))
        z0 = vy.ground_z(px)
        h = st.post_height_m / 2
        geoms.append(
            f'<geom type="box" size="0.04 0.04 {h:.3f}" pos="{px:.3f} {py:.3f} {z0 + h:.3f}" '
            f'rgba="{_rgba(_jitter(rng, st.post_color, 0.1))}"/>'
        )
        circles.append((px, py, 0.057))
        kinds.append(2)
    wire_z = np.linspace(trunk_h, min(top, st.post_height_m) - 0.1, st.wires)
    for a, b in zip(post_x[:-1], post_x[1:], strict=True):
        (ax, ay), (bx, by) = at(float(a)), at(float(b))
        for wz in wire_z:
            za, zb = vy.ground_z(ax) + wz, vy.ground_z(bx) + wz
            geoms.append(
                f'<geom type="capsule" size="0.004" fromto="{ax:.3f} {ay:.3f} {za:.3f} {bx:.3f} '
                f'{by:.3f} {zb:.3f}" rgba="0.55 0.55 0.55 1"/>'
            )
    # Vines: trunk, and leaves or canes.
    vine_sp = _u(rng, st.vine_spacing_m)
    vx = float(rng.uniform(0.2, vine_sp))
    while vx < length - 0.1:
        tx, ty = at(vx)
        tx += float(rng.normal(0, 0.03))
        ty += float(rng.normal(0, 0.03))
        z0 = vy.ground_z(tx)
        r = float(rng.uniform(0.03, 0.055))
        geoms.append(
            f'<geom type="capsule" size="{r:.3f}" fromto="{tx:.3f} {ty:.3f} {z0:.3f} {tx:.3f} '
            f'{ty:.3f} {z0 + trunk_h:.3f}" rgba="{_rgba(_jitter(rng, st.trunk_color, 0.15))}"/>'
        )
        circles.append((tx, ty, r))
        kinds.append(1)
        for _ in range(st.canes_per_vine):
            ang = rng.uniform(-0.6, 0.6)
            lean = rng.uniform(-0.25, 0.25)
            cl = rng.uniform(0.5, top - trunk_h + 0.2)
            dx = math.sin(ang) * cl
            dy = lean * cl
            cz = z0 + trunk_h
            geoms.append(
                f'<geom type="capsule" size="0.012" fromto="{tx:.3f} {ty:.3f} {cz:.3f} '
                f'{tx + dx:.3f} {ty + dy:.3f} {cz + math.cos(ang) * cl:.3f}" '
                f'rgba="{_rgba(_jitter(rng, st.cane_color, 0.2))}"/>'
            )
            circles.append((tx + dx / 2, ty + dy / 2, max(abs(dy) / 2, 0.02)))
            kinds.append(0)
        vx += vine_sp * float(rng.uniform(0.85, 1.15))
    # Undergrowth: low clumps of weeds along the vine line (grass coloured).
    # Outer rows are seen only through the inner ones: half the clusters is enough.
    thin = 1.0 if abs(offset) < vy.spacing_m else 0.5
    n_under = int(st.undergrowth_per_m * length * thin)
    for _ in range(n_under):
        ux = float(rng.uniform(0.0, length))
        cx, cy = at(ux)
        cy += float(rng.uniform(-thick / 3, thick / 3))
        hz = _u(rng, st.undergrowth_height_m) / 2
        r = float(rng.uniform(0.12, 0.22))
        c = _jitter(rng, st.grass if st.grass_share > 0 else st.leaf_colors[0], 0.25)
        geoms.append(
            f'<geom type="ellipsoid" size="{r:.3f} {r * 0.8:.3f} {hz:.3f}" '
            f'pos="{cx:.3f} {cy:.3f} {vy.ground_z(cx) + hz * 0.8:.3f}" rgba="{_rgba(c)}"/>'
        )
        circles.append((cx, cy, r))
        kinds.append(0)
    # Leaf clusters, skipping the holes.
    bottom = max(trunk_h - st.canopy_drop_m, 0.2)
    n_leaves = int(st.leaf_density * length * (top - bottom) * thin)
    if n_leaves == 0:
        return
    xs = rng.uniform(0.0, length, n_leaves)
    zs = rng.uniform(bottom, top, n_leaves)
    # A little thinner at the bottom (the fruit zone) and the top.
    frac = (zs - bottom) / (top - bottom)
    half = thick / 2 * (0.8 + 0.2 * np.sin(np.pi * frac))
    lat = rng.uniform(-1.0, 1.0, n_leaves) * half
    sizes = rng.uniform(st.leaf_size_m[0], st.leaf_size_m[1], (n_leaves, 3)) * [1.0, 1.0, 0.7]
    colors = rng.integers(0, len(st.leaf_colors), n_leaves)
    shade = rng.uniform(0.8, 1.2, n_leaves)
    for i in range(n_leaves):
        x, z = float(xs[i]), float(zs[i])
        if any(abs(x - hx) < hl and lo <= z <= hi for hx, hl, lo, hi in holes):
            continue
        cx, cy = at(x)
        cy += float(lat[i])
        c = np.clip(np.asarray(st.leaf_colors[colors[i]]) * shade[i], 0, 1)
        sx, sy, sz = sizes[i]
        geoms.append(
            f'<geom type="ellipsoid" size="{sx:.3f} {sy:.3f} {sz:.3f}" '
            f'pos="{cx:.3f} {cy:.3f} {vy.ground_z(cx) + z:.3f}" '
            f'rgba="{c[0]:.3f} {c[1]:.3f} {c[2]:.3f} 1"/>'
        )
        circles.append((cx, cy, float(max(sx, sy))))
        kinds.append(0)


def _add_fences(
    vy: Vineyard,
    geoms: list[str],
    circles: list[tuple[float, float, float]],
    kinds: list[int],
) -> None:
    """A post fence across each headland's outer edge, over the whole block's width."""
    offs = vy.row_offsets()
    lo, hi = min(offs) - vy.spacing_m, max(offs) + vy.spacing_m
    for x in (vy.length_m + vy.headland_m, -vy.headland_m):
        base = float(vy.centerline_y(min(max(x, 0.0), vy.length_m)))
        z0 = vy.ground_z(x)
        ys = np.arange(base + lo, base + hi + 1e-6, 2.0)
        for y in ys:
            geoms.append(
                f'<geom type="box" size="0.05 0.05 0.6" pos="{x:.3f} {y:.3f} {z0 + 0.6:.3f}" '
                'rgba="0.50 0.42 0.32 1"/>'
            )
            circles.append((x, float(y), 0.071))
            kinds.append(2)
        for y in np.arange(ys[0], ys[-1], 0.3):  # the wires: a robot does not pass
            circles.append((x, float(y), 0.02))
            kinds.append(2)
        for wz in (0.5, 1.0):
            geoms.append(
                f'<geom type="capsule" size="0.006" fromto="{x:.3f} {ys[0]:.3f} {z0 + wz:.3f} '
                f'{x:.3f} {ys[-1]:.3f} {z0 + wz:.3f}" rgba="0.55 0.55 0.55 1"/>'
            )


def _obstacle_geom(vy: Vineyard, rng: np.random.Generator, ob: Obstacle) -> str:
    z0 = vy.ground_z(ob.x)
    if ob.kind == "person":
        r, _, h = ob.size
        color = _rgba((float(rng.uniform(0.1, 0.8)), float(rng.uniform(0.1, 0.5)), 0.6))
        return (
            f'<geom type="capsule" size="{r:.3f}" fromto="{ob.x:.3f} {ob.y:.3f} {z0 + r:.3f} '
            f'{ob.x:.3f} {ob.y:.3f} {z0 + h - r:.3f}" rgba="{color}"/>'
        )
    hx, hy, hz = ob.size
    return (
        f'<geom type="box" size="{hx:.3f} {hy:.3f} {hz:.3f}" pos="{ob.x:.3f} {ob.y:.3f} '
        f'{z0 + hz:.3f}" rgba="0.75 0.45 0.15 1"/>'
    )


def _scene_xml(
    vy: Vineyard,
    rng: np.random.Generator,
    geoms: list[str],
    offscreen: tuple[int, int],
    shadows: bool,
) -> str:
    st = vy.style
    grass_mark = st.grass if st.grass_share > 0.3 else st.soil_mark
    extent = max(vy.length_m, 10.0) + 60.0
    tilt = math.degrees(math.atan(vy.slope))
    # A distant tree line beyond each headland: gives the RGB image a horizon (depth > 8 m).
    far = []
    for x in (vy.length_m + rng.uniform(25, 40), -rng.uniform(25, 40)):
        far.append(
            f'<geom type="box" size="1.5 {extent:.1f} {rng.uniform(2.5, 5):.2f}" '
            f'pos="{x:.2f} 0 {vy.ground_z(float(x)):.2f}" rgba="0.15 0.25 0.12 1"/>'
        )
    sd = vy.sun_dir
    body = "\n    ".join(geoms + far)
    return f"""<mujoco model="vineyard-{st.name}-{vy.seed}">
  <compiler angle="degree"/>
  <statistic extent="1" center="0 0 0"/>
  <visual>
    <global offwidth="{offscreen[0]}" offheight="{offscreen[1]}"/>
    <quality shadowsize="{2048 if shadows else 0}" offsamples="0" numslices="8" numstacks="4"/>
    <map znear="0.05" zfar="{extent * 2:.0f}" haze="0.15"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.15 0.15 0.15" specular="0 0 0"/>
    <rgba haze="{_rgba(st.sky_horizon)}"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="{_rgba(st.sky_top)[:-2]}"
      rgb2="{_rgba(st.sky_horizon)[:-2]}" width="64" height="64"/>
    <texture name="soil" type="2d" builtin="flat" mark="random"
      random="{0.25 + st.grass_share / 2:.2f}"
      rgb1="{_rgba(st.soil)[:-2]}" markrgb="{_rgba(grass_mark)[:-2]}" width="256" height="256"/>
    <material name="soil" texture="soil" texrepeat="{extent / 2:.0f} {extent / 2:.0f}"
      specular="0" shininess="0"/>
  </asset>
  <worldbody>
    <light name="sun" directional="true" castshadow="{"true" if shadows else "false"}"
      pos="0 0 20" dir="{sd[0]:.3f} {sd[1]:.3f} {sd[2]:.3f}" diffuse="0.75 0.72 0.65"
      ambient="0.25 0.25 0.27" specular="0 0 0"/>
    <geom name="ground" type="plane" size="{extent:.0f} {extent:.0f} 0.1" material="soil"
      euler="0 {-tilt:.4f} 0"/>
    <camera name="color" pos="0 0 1" xyaxes="0 -1 0 0 0 1"/>
    <camera name="depth" pos="0 0 1" xyaxes="0 -1 0 0 0 1"/>
    {body}
  </worldbody>
</mujoco>
"""
