"""The sim-to-real proxy: vine rows drawn by a renderer of its own, held out of all training.

Real photos are not available here, so this module stands in for them with a visual family
the network never sees: numpy/OpenCV ray casting of an ideal row geometry, sharing no code
with the MuJoCo simulator or its synthetic path (other textures, other colours, another
season, another camera). Every pixel's ray is cut with the ground plane, the canopy faces of
the rows on both sides (with a ragged top and a see-through trunk zone), the posts and the
wires, and a tree line behind the row end; what it misses is sky. Textures are multi-octave
value noise looked up in world coordinates (so they shrink with distance as real ones do),
in one of the :data:`STYLES`.

Ground truth per frame: the camera's yaw relative to the row (REP 103: > 0 turned left, so
the row runs to the right of the optical axis, the ``left`` class), its lateral offset from
the lane centre, height, pitch, roll and field of view. Every scene is written twice, as
drawn and mirrored left-right (label and yaw swapped): the mirror of a scene is a scene, so
the pair checks a model's left/right symmetry exactly.

Nobody trains or tunes on it: it is a measurement set (``vinenav dataset proxy``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from vinenav.core.types import LABELS

#: Looks the proxy can take; none is the simulator's green summer canopy.
STYLES: dict[str, dict[str, tuple[tuple[int, int, int], ...]]] = {
    # Late autumn: red, rust and yellow leaves, straw stubble, grey-blue sky.
    "autumn": {
        "leaf": ((150, 40, 25), (200, 95, 30), (215, 170, 55), (110, 45, 30)),
        "ground": ((150, 125, 80), (120, 95, 60), (175, 150, 100)),
        "sky": ((170, 185, 200), (215, 220, 225)),
        "wood": ((95, 75, 60), (70, 55, 45)),
        "trees": ((70, 60, 45), (110, 80, 40)),
    },
    # Dry late summer under haze: olive-grey leaves, pale dusty soil, white sky.
    "dusty": {
        "leaf": ((95, 105, 60), (135, 130, 80), (70, 80, 50), (160, 150, 95)),
        "ground": ((200, 185, 160), (170, 150, 125), (215, 205, 185)),
        "sky": ((225, 225, 220), (240, 238, 230)),
        "wood": ((120, 110, 100), (90, 80, 70)),
        "trees": ((90, 95, 70), (60, 70, 55)),
    },
}


@dataclass(frozen=True)
class ProxyScene:
    """One camera pose in one row; lengths in metres, angles in degrees."""

    yaw_deg: float = 0.0
    offset_m: float = 0.0  # > 0: camera left of the lane centre (REP 103 y)
    height_m: float = 0.9
    pitch_deg: float = 0.0  # > 0: camera tilted down
    roll_deg: float = 0.0
    hfov_deg: float = 60.0
    row_spacing_m: float = 2.4
    canopy_bottom_m: float = 0.5
    canopy_top_m: float = 1.7
    post_spacing_m: float = 6.0
    row_length_m: float = 60.0
    style: str = "autumn"
    sun_azimuth_deg: float = 40.0
    seed: int = 0


@dataclass(frozen=True)
class ProxyConfig:
    """How scenes are drawn at random (uniform within each range)."""

    boundary_deg: float = 10.0  # |yaw| below it is "center"
    margin_deg: float = 3.0  # no yaw within this of the boundary: the class is ambiguous there
    yaw_max_deg: float = 60.0
    offset_share: float = 0.25  # |offset| up to this share of the row spacing
    hfov_deg: tuple[float, float] = (45.0, 95.0)
    height_m: tuple[float, float] = (0.5, 1.4)
    pitch_deg: tuple[float, float] = (-6.0, 14.0)
    roll_deg: tuple[float, float] = (-4.0, 4.0)
    row_spacing_m: tuple[float, float] = (2.0, 3.0)
    styles: tuple[str, ...] = tuple(STYLES)
    size: tuple[int, int] = (240, 320)  # H, W

    def __post_init__(self) -> None:
        if not 0 < self.boundary_deg < self.yaw_max_deg:
            raise ValueError(
                f"boundary_deg {self.boundary_deg} must lie in (0, yaw_max_deg {self.yaw_max_deg})"
            )
        if not 0 <= self.margin_deg < self.boundary_deg:
            raise ValueError(f"margin_deg {self.margin_deg} must lie in [0, boundary_deg)")
        unknown = [s for s in self.styles if s not in STYLES]
        if unknown:
            raise ValueError(f"unknown proxy style {unknown[0]!r} (known: {', '.join(STYLES)})")


def truth_label(yaw_deg: float, boundary_deg: float) -> str:
    """``center`` below the boundary, ``left`` for a camera turned left (yaw > 0)."""
    if abs(yaw_deg) < boundary_deg:
        return "center"
    return "left" if yaw_deg > 0 else "right"


def _noise(rng: np.random.Generator, size: int = 256, octaves: int = 4) -> np.ndarray:
    """Tileable multi-octave value noise in [0, 1], float32 size x size."""
    out = np.zeros((size, size), np.float32)
    amp, total = 1.0, 0.0
    for o in range(octaves):
        cells = 4 * 2**o
        grid = rng.random((cells, cells)).astype(np.float32)
        grid = np.vstack([grid, grid[:1]])
        grid = np.hstack([grid, grid[:, :1]])
        up = cv2.resize(
            grid, (size + size // cells, size + size // cells), interpolation=cv2.INTER_CUBIC
        )
        out += amp * up[:size, :size]
        total += amp
        amp *= 0.5
    out /= total
    lo, hi = float(out.min()), float(out.max())
    return (out - lo) / max(hi - lo, 1e-6)


def _palette(values: np.ndarray, colours: Sequence[tuple[int, int, int]]) -> np.ndarray:
    """Map [0, 1] values to RGB by piecewise-linear interpolation between ``colours``."""
    c = np.asarray(colours, np.float32)
    pos = np.clip(values, 0.0, 1.0) * (len(c) - 1)
    i = np.minimum(pos.astype(np.int32), len(c) - 2)
    f = (pos - i)[..., None]
    return c[i] * (1 - f) + c[i + 1] * f


def _lookup(tex: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Tileable texture lookup at float texel coordinates (wrapped)."""
    n = tex.shape[0]
    return cv2.remap(
        tex,
        np.mod(u, n).astype(np.float32),
        np.mod(v, n).astype(np.float32),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_WRAP,
    )


def _rays(scene: ProxyScene, h: int, w: int) -> tuple[np.ndarray, float]:
    """World ray directions (h, w, 3) (x along the row, y left, z up) and the focal length."""
    fx = (w / 2) / math.tan(math.radians(scene.hfov_deg) / 2)
    cx, cy = (w - 1) / 2, (h - 1) / 2
    uu, vv = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    # Camera-local: forward, left, up.
    local = np.stack([np.ones_like(uu), (cx - uu) / fx, (cy - vv) / fx], axis=-1)
    yaw, pitch, roll = (math.radians(a) for a in (scene.yaw_deg, scene.pitch_deg, scene.roll_deg))
    rx = np.array(
        [[1, 0, 0], [0, math.cos(roll), -math.sin(roll)], [0, math.sin(roll), math.cos(roll)]]
    )
    # Pitch down: forward tips towards -z.
    ry = np.array(
        [[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0], [-math.sin(pitch), 0, math.cos(pitch)]]
    )
    rz = np.array(
        [[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]
    )
    rot = rz @ ry @ rx
    return local @ rot.T, fx


def render(scene: ProxyScene, size: tuple[int, int] = (240, 320)) -> np.ndarray:
    """The RGB view (H x W x 3 uint8) of ``scene``."""
    if scene.style not in STYLES:
        raise ValueError(f"unknown proxy style {scene.style!r} (known: {', '.join(STYLES)})")
    h, w = size
    style = STYLES[scene.style]
    rng = np.random.default_rng(scene.seed)
    d, fx = _rays(scene, h, w)
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    oy, oz = scene.offset_m, scene.height_m
    inf = np.full((h, w), np.inf)

    # Sky: gradient with cloud noise by direction.
    elev = np.arctan2(dz, np.hypot(dx, dy))
    azim = np.arctan2(dy, dx)
    clouds = _lookup(_noise(rng), azim * 200.0, elev * 400.0)
    sky_c = np.asarray(style["sky"], np.float32)
    t_sky = np.clip(elev / 0.6, 0, 1)[..., None]
    image = sky_c[1] * (1 - t_sky) + sky_c[0] * t_sky
    image = image * (0.85 + 0.3 * clouds[..., None]).astype(np.float32)
    depth = inf.copy()

    def paint(t: np.ndarray, mask: np.ndarray, colour: np.ndarray) -> None:
        nonlocal image, depth
        hit = mask & (t > 0) & (t < depth)
        image = np.where(hit[..., None], colour, image)
        depth = np.where(hit, t, depth)

    with np.errstate(divide="ignore", invalid="ignore"):
        # Tree line behind the row end: a vertical plane with a noisy top.
        x_end = scene.row_length_m + 8.0
        t = (x_end - 0.0) / dx
        py, pz = oy + t * dy, oz + t * dz
        top = 4.0 + 5.0 * _lookup(_noise(rng, octaves=3), py * 6.0, np.zeros_like(py))
        tex = _lookup(_noise(rng), py * 40.0, pz * 40.0)
        paint(t, (dx > 0) & (pz >= 0) & (pz < top), _palette(tex, style["trees"]))

        # Ground: soil/stubble, a tyre track each side of the lane centre.
        t = -oz / dz
        gx, gy = t * dx, oy + t * dy
        g_tex = _noise(rng)
        g = 0.6 * _lookup(g_tex, gx * 30.0, gy * 30.0) + 0.4 * _lookup(
            g_tex, gx * 300.0, gy * 300.0
        )
        lane = np.mod(gy + scene.row_spacing_m / 2, scene.row_spacing_m) - scene.row_spacing_m / 2
        track = np.exp(-(((np.abs(lane) - 0.6) / 0.15) ** 2))
        gcol = (
            _palette(0.75 * g + 0.25 * (1 - track), style["ground"]) * (1 - 0.15 * track)[..., None]
        )
        paint(t, (dz < 0) & (gx < x_end), gcol.astype(np.float32))

        leaf_tex = _noise(rng)
        gap_tex = _noise(rng, octaves=3)
        wood = np.asarray(style["wood"], np.float32)
        sun = math.radians(scene.sun_azimuth_deg)
        vine_spacing = 1.0
        for k in (-2, -1, 0, 1):  # the faces at y = (k + 1/2) * spacing: two rows each side
            y_face = (k + 0.5) * scene.row_spacing_m
            t = (y_face - oy) / dy
            px, pz = t * dx, oz + t * dz
            inside = (px > 0) & (px < scene.row_length_m)
            # Faces turned to the sun are brighter (the two sides of a row differ).
            lit = 0.75 + 0.25 * math.sin(sun) * (1 if y_face > oy else -1)
            ragged = 0.25 * _lookup(gap_tex, px * 25.0, np.full_like(px, 7.0 + k * 31.0))
            # Leaf clusters: a coarse colour field times a fine one (single leaves, ~3 cm).
            coarse = _lookup(leaf_tex, px * 40.0 + k * 97.0, pz * 40.0)
            fine = _lookup(leaf_tex, px * 420.0 + k * 57.0, pz * 420.0)
            leaf = np.clip(0.55 * coarse + 0.45 * fine, 0, 1)
            holes = _lookup(gap_tex, px * 300.0 + k * 13.0, pz * 300.0) > 0.8
            canopy = (
                inside & (pz > scene.canopy_bottom_m) & (pz < scene.canopy_top_m + ragged) & ~holes
            )
            shade = 0.6 + 0.6 * fine[..., None] ** 1.5
            colour = _palette(leaf, style["leaf"]) * lit * shade
            paint(t, canopy, colour.astype(np.float32))
            # Trunks below the canopy every vine spacing, posts every post spacing.
            xm = np.mod(px + k * 0.37, vine_spacing)
            trunk = inside & (pz >= 0) & (pz <= scene.canopy_bottom_m + 0.1) & (xm < 0.06)
            paint(t, trunk, wood[1] * lit)
            pm = np.mod(px, scene.post_spacing_m)
            post = inside & (pz >= 0) & (pz < scene.canopy_top_m + 0.35) & (pm < 0.08)
            paint(t, post, wood[0] * lit * 1.1)
            # Wires: thin at any distance is sub-pixel; drawn at least ~1 px wide.
            for z_wire in (scene.canopy_bottom_m, scene.canopy_top_m + 0.25):
                half = np.maximum(0.008, 0.6 * t / fx)
                wire = inside & (np.abs(pz - z_wire) < half)
                paint(t, wire, np.array([60.0, 60.0, 65.0], np.float32))

    # Haze with distance, then sensor blur and noise.
    fog = (1 - np.exp(-np.where(np.isfinite(depth), depth, 1e9) / 120.0))[..., None]
    image = image * (1 - fog) + sky_c[1] * fog
    image = cv2.GaussianBlur(image.astype(np.float32), (0, 0), 0.6)
    image += rng.normal(0, 3.0, image.shape).astype(np.float32)
    return np.clip(image, 0, 255).astype(np.uint8)


def draw_scene(rng: np.random.Generator, config: ProxyConfig, label: str, seed: int) -> ProxyScene:
    """A random scene of class ``label`` (yaw drawn inside the class, away from the boundary)."""
    b, m, top = config.boundary_deg, config.margin_deg, config.yaw_max_deg
    if label == "center":
        yaw = float(rng.uniform(-(b - m), b - m))
    else:
        yaw = float(rng.uniform(b + m, top)) * (1 if label == "left" else -1)
    spacing = float(rng.uniform(*config.row_spacing_m))
    bottom = float(rng.uniform(0.35, 0.7))
    return ProxyScene(
        yaw_deg=yaw,
        offset_m=float(rng.uniform(-1, 1)) * config.offset_share * spacing,
        height_m=float(rng.uniform(*config.height_m)),
        pitch_deg=float(rng.uniform(*config.pitch_deg)),
        roll_deg=float(rng.uniform(*config.roll_deg)),
        hfov_deg=float(rng.uniform(*config.hfov_deg)),
        row_spacing_m=spacing,
        canopy_bottom_m=bottom,
        canopy_top_m=bottom + float(rng.uniform(0.9, 1.4)),
        post_spacing_m=float(rng.uniform(4.0, 8.0)),
        row_length_m=float(rng.uniform(30.0, 90.0)),
        style=str(rng.choice(list(config.styles))),
        sun_azimuth_deg=float(rng.uniform(-180, 180)),
        seed=seed,
    )


def mirrored(scene: ProxyScene) -> ProxyScene:
    """The scene the left-right mirror of ``scene``'s image shows (yaw, offset, roll negated)."""
    return ProxyScene(
        **(
            asdict(scene)
            | {
                "yaw_deg": -scene.yaw_deg,
                "offset_m": -scene.offset_m,
                "roll_deg": -scene.roll_deg,
                "sun_azimuth_deg": -scene.sun_azimuth_deg,
            }
        )
    )


def write_proxy(out: str | Path, pairs: int, seed: int, config: ProxyConfig | None = None) -> list:
    """``pairs`` scenes (classes in turn), each written as drawn and mirrored, into ``out`` in
    the data-set layout (split ``test``, source ``proxy``, domain = style); ``truth.csv``
    has every frame's pose, ``proxy.json`` the settings. Returns the samples."""
    from vinenav.datasets.layout import Sample, write_manifest

    config = config or ProxyConfig()
    root = Path(out)
    for label in LABELS:
        (root / label).mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    samples: list[Sample] = []
    truth = ["path,pair,yaw_deg,offset_m,height_m,pitch_deg,roll_deg,hfov_deg,row_spacing_m,style"]
    for i in range(pairs):
        scene = draw_scene(rng, config, LABELS[i % len(LABELS)], seed * 100_003 + i)
        rgb = render(scene, config.size)
        for tag, s, img in (("a", scene, rgb), ("b", mirrored(scene), rgb[:, ::-1])):
            label = truth_label(s.yaw_deg, config.boundary_deg)
            rel = f"{label}/proxy_{seed}_{i:05d}{tag}.png"
            if not cv2.imwrite(str(root / rel), np.ascontiguousarray(img[:, :, ::-1])):
                raise OSError(f"{root / rel}: cannot write image")
            samples.append(Sample(rel, label, "proxy", s.style, "test", round(s.yaw_deg, 4)))
            truth.append(
                f"{rel},{i},{s.yaw_deg:.4f},{s.offset_m:.4f},{s.height_m:.4f},{s.pitch_deg:.4f},"
                f"{s.roll_deg:.4f},{s.hfov_deg:.3f},{s.row_spacing_m:.4f},{s.style}"
            )
    (root / "truth.csv").write_text("\n".join(truth) + "\n", encoding="utf-8")
    (root / "proxy.json").write_text(
        json.dumps({"pairs": pairs, "seed": seed, "config": asdict(config)}, indent=2) + "\n",
        encoding="utf-8",
    )
    write_manifest(root, samples)
    return samples
