"""Labelled RGB frames for the CNN backup, rendered in procedural vineyards.

Like the paper's videos: ``center`` frames look along the row (yaw ~ 0), ``left`` frames have
the camera turned ~45 deg towards the left side of the row (yaw > 0 in REP 103), ``right``
frames ~45 deg towards the right side (yaw < 0). Each vineyard model is built once and
rendered for many frames from random places in its lane, with random mount height, pitch,
roll, sun, exposure and white balance. Only colour is rendered, directly at the requested
size with the colour intrinsics scaled (the same as resizing a 640x480 frame).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

from vinenav.core.camera import CameraConfig
from vinenav.core.types import LABELS
from vinenav.datasets.layout import (
    MANIFEST,
    OOD_DIR,
    OOD_SOURCE,
    Sample,
    append_manifest,
    write_manifest,
)
from vinenav.errors import ConfigError
from vinenav.sim.camera import CameraPose, RgbdCamera
from vinenav.sim.sensor import ColorJitter, SensorConfig, apply_rgb
from vinenav.sim.vineyard import PRESETS, Vineyard, generate
from vinenav.synthetic.textures import (
    ground_texture,
    random_colour,
    random_texture_image,
    shade_texture,
    value_noise,
)

import mujoco  # noqa: E402  isort: skip  (vinenav.sim set MUJOCO_GL above)


#: ``dataset synth --style``: classic (the paper's frames, the old data path, reproducible)
#: or randomized (continuous yaw and per-vineyard/per-image randomisation for the real world).
STYLES: tuple[str, ...] = ("classic", "randomized")


@dataclass(frozen=True)
class YawRanges:
    """Camera yaw relative to the row (deg, REP 103) for each class: centre and half width."""

    center: tuple[float, float] = (0.0, 7.0)
    left: tuple[float, float] = (45.0, 10.0)
    right: tuple[float, float] = (-45.0, 10.0)

    def draw(self, label: str, rng: np.random.Generator) -> float:
        mid, half = getattr(self, label)
        return float(rng.uniform(mid - half, mid + half))


@dataclass(frozen=True)
class ContinuousYaw:
    """Every yaw in [-max_deg, max_deg], the class from the boundary: |yaw| <= boundary_deg is
    centre, yaw > boundary_deg left (the camera turned towards the row's left side), below
    -boundary_deg right. Classes stay balanced: the yaw is uniform within the drawn class."""

    max_deg: float = 60.0
    boundary_deg: float = 10.0

    def __post_init__(self) -> None:
        if not 0.0 < self.boundary_deg < self.max_deg <= 90.0:
            raise ConfigError(
                f"need 0 < boundary_deg < max_deg <= 90, got {self.boundary_deg}, {self.max_deg}"
            )

    def draw(self, label: str, rng: np.random.Generator) -> float:
        b, m = self.boundary_deg, self.max_deg
        lo, hi = {"center": (-b, b), "left": (b, m), "right": (-m, -b)}[label]
        return float(rng.uniform(lo, hi))


@dataclass(frozen=True)
class Randomization:
    """What ``--style randomized`` varies that the network must learn to ignore: per vineyard
    the colour camera's horizontal field of view; per image the mount height, pitch and roll,
    the sun, exposure and white balance (SensorConfig), blur (defocus or motion), sensor noise
    and JPEG compression."""

    hfov_deg: tuple[float, float] = (40.0, 100.0)
    height_m: tuple[float, float] = (0.3, 1.5)
    pitch_deg: tuple[float, float] = (-15.0, 15.0)
    roll_deg: tuple[float, float] = (-5.0, 5.0)
    blur_share: float = 0.4
    jpeg_share: float = 0.5
    noise_sd: tuple[float, float] = (0.0, 8.0)
    #: Textures, colours, leaves, lane clutter and row-end objects (:class:`Appearance`).
    look: Appearance = field(default_factory=lambda: Appearance())


# --- appearance randomisation (--style randomized) ------------------------------------------

#: Out-of-distribution kinds (no vineyard row in view): the frames train a uniform target.
OOD_KINDS: tuple[str, ...] = ("headland", "wall", "sky", "person", "noise")
#: Texture slots added to every randomised vineyard (material name prefix ``rt_``).
_SLOTS: tuple[str, ...] = ("leaf", "wood", "post", "weed", "prop", "wall")


@dataclass(frozen=True)
class Appearance:
    """What ``--style randomized`` draws per vineyard (textures, colours, leaves, lane
    clutter, what stands at the row end) and per image (colour jitter of every part)."""

    textures: bool = True
    texture_px: int = 96
    contrast: tuple[float, float] = (0.15, 0.6)
    #: Share of leaf clusters kept (bare winter canopy to full summer) and their size gain.
    leaf_keep: tuple[float, float] = (0.55, 1.0)
    leaf_scale: tuple[float, float] = (0.75, 1.25)
    #: Leaf hue (deg): reds, yellows, greens; weeds and grass similar.
    leaf_hue_deg: tuple[float, float] = (0.0, 150.0)
    soil_hue_deg: tuple[float, float] = (0.0, 60.0)
    lane_weeds_per_m: tuple[float, float] = (0.0, 3.0)
    stones_per_m: tuple[float, float] = (0.0, 3.0)
    tracks_share: float = 0.6
    row_end_objects: tuple[int, int] = (0, 6)
    frame_jitter: float = 0.12  # per-image gain of each part's colour, +-


def _hsv_range(
    rng: np.random.Generator,
    hue: tuple[float, float],
    s: tuple[float, float],
    v: tuple[float, float],
) -> tuple[float, float, float]:
    return random_colour(rng, hue, s, v)


def _box(
    name: str,
    size: Sequence[float],
    pos: Sequence[float],
    rgba: Sequence[float],
    yaw_deg: float = 0.0,
    group: int = 0,
    kind: str = "box",
) -> str:
    sz = " ".join(f"{v:.3f}" for v in size)
    ps = " ".join(f"{v:.3f}" for v in pos)
    col = " ".join(f"{v:.3f}" for v in rgba)
    return (
        f'<geom name="{name}" type="{kind}" size="{sz}" pos="{ps}" euler="0 0 {yaw_deg:.2f}" '
        f'rgba="{col}" group="{group}"/>'
    )


def decorate_xml(vy: Vineyard, rng: np.random.Generator, look: Appearance) -> str:
    """``vy.xml`` with texture slots, lane clutter (tyre tracks, stones, weeds), row-end
    objects (trees, buildings, a vehicle, a person) and the hidden props of the
    out-of-distribution frames (a wall and a person, moved in front of the camera)."""
    xml = vy.xml
    s = look.texture_px
    assets = "".join(
        f'\n    <texture name="rt_{k}" type="2d" builtin="flat" rgb1="1 1 1" width="{s}" '
        f'height="{s}"/>\n    <material name="rt_{k}" texture="rt_{k}" texuniform="true" '
        f'texrepeat="{3 if k in ("prop", "wall") else 8} {3 if k in ("prop", "wall") else 8}" '
        'specular="0" shininess="0"/>'
        for k in _SLOTS
    )
    xml = xml.replace("</asset>", assets + "\n  </asset>", 1)
    geoms: list[str] = []
    length = vy.length_m
    tilt = math.degrees(math.atan(vy.slope))
    if rng.random() < look.tracks_share:
        half = float(rng.uniform(0.45, 0.8))
        width = float(rng.uniform(0.15, 0.35))
        dark = float(rng.uniform(0.55, 0.85))
        for k, x in enumerate(np.arange(0.5, length + 6.0, 1.0)):
            xc = float(min(x, length))
            head = math.degrees(float(vy.centerline_heading(xc)))
            for side in (-1, 1):
                y = float(vy.centerline_y(xc)) + side * (half + float(rng.normal(0, 0.03)))
                geoms.append(
                    f'<geom name="rt_track_{k}_{side + 1}" type="box" size="0.52 {width / 2:.3f} '
                    f'0.004" pos="{x:.3f} {y:.3f} {vy.ground_z(float(x)) + 0.002:.3f}" '
                    f'euler="0 {-tilt:.3f} {head:.2f}" rgba="{dark:.3f} {dark:.3f} {dark:.3f} 1"/>'
                )
    margin = vy.spacing_m / 2 - 0.35
    n_stones = int(rng.uniform(*look.stones_per_m) * length)
    for k in range(n_stones):
        x = float(rng.uniform(0.0, length))
        y = float(vy.centerline_y(x)) + float(rng.uniform(-margin, margin))
        r = float(rng.uniform(0.02, 0.1))
        g = float(rng.uniform(0.35, 0.75))
        geoms.append(
            _box(
                f"rt_stone_{k}",
                (r, r * 0.8, r * 0.5),
                (x, y, vy.ground_z(x) + r * 0.2),
                (g, g * 0.97, g * 0.93, 1),
                float(rng.uniform(0, 180)),
                kind="ellipsoid",
            )
        )
    n_weeds = int(rng.uniform(*look.lane_weeds_per_m) * length)
    for k in range(n_weeds):
        x = float(rng.uniform(0.0, length))
        y = float(vy.centerline_y(x)) + float(rng.uniform(-margin - 0.2, margin + 0.2))
        r = float(rng.uniform(0.05, 0.25))
        hz = float(rng.uniform(0.03, 0.25))
        geoms.append(
            _box(
                f"rt_weed_{k}",
                (r, r * float(rng.uniform(0.5, 1.0)), hz),
                (x, y, vy.ground_z(x) + hz * 0.5),
                (0.3, 0.45, 0.2, 1),
                float(rng.uniform(0, 180)),
                kind="ellipsoid",
            )
        )
    for k in range(int(rng.integers(look.row_end_objects[0], look.row_end_objects[1] + 1))):
        x = length + float(rng.uniform(4.0, 30.0))
        y = float(vy.centerline_y(length)) + float(rng.uniform(-14.0, 14.0))
        z0 = vy.ground_z(min(x, length))
        what = rng.choice(["tree", "tree", "building", "vehicle", "person"])
        col = _hsv_range(rng, (0, 360), (0.0, 0.7), (0.2, 0.9))
        if what == "tree":
            h = float(rng.uniform(3.0, 9.0))
            r = float(rng.uniform(1.2, 3.5))
            geoms.append(
                f'<geom name="rt_end_{k}_t" type="capsule" size="0.15" fromto="{x:.2f} {y:.2f} '
                f'{z0:.2f} {x:.2f} {y:.2f} {z0 + h - r:.2f}" rgba="0.3 0.22 0.15 1"/>'
            )
            leaf = _hsv_range(rng, (40, 140), (0.3, 0.8), (0.15, 0.5))
            geoms.append(
                _box(
                    f"rt_end_{k}_c",
                    (r, r, r * float(rng.uniform(0.7, 1.3))),
                    (x, y, z0 + h - r * 0.5),
                    (*leaf, 1),
                    kind="ellipsoid",
                )
            )
        elif what == "building":
            sx, sy, sz = rng.uniform(2.0, 8.0), rng.uniform(3.0, 12.0), rng.uniform(2.0, 6.0)
            geoms.append(
                _box(
                    f"rt_end_{k}_b",
                    (sx, sy, sz),
                    (x + sx, y, z0 + sz),
                    (*col, 1),
                    float(rng.uniform(-30, 30)),
                )
            )
        elif what == "vehicle":
            yaw = float(rng.uniform(0, 180))
            geoms.append(_box(f"rt_end_{k}_v", (1.8, 0.9, 0.6), (x, y, z0 + 0.9), (*col, 1), yaw))
            geoms.append(_box(f"rt_end_{k}_w", (0.7, 0.85, 0.45), (x, y, z0 + 1.9), (*col, 1), yaw))
        else:
            geoms.append(
                f'<geom name="rt_end_{k}_p" type="capsule" size="0.22" fromto="{x:.2f} {y:.2f} '
                f'{z0 + 0.22:.2f} {x:.2f} {y:.2f} {z0 + 1.5:.2f}" rgba="{col[0]:.3f} '
                f'{col[1]:.3f} {col[2]:.3f} 1"/>'
            )
    # Out-of-distribution props, far away until a frame moves them (group 1: never culled).
    geoms.append(_box("rt_ood_wall", (0.05, 6.0, 4.0), (-500, 0, -50), (0.7, 0.6, 0.5, 1), group=1))
    geoms.append(
        '<geom name="rt_ood_person" type="capsule" size="0.3 0.6" pos="-500 0 -50" '
        'rgba="0.4 0.3 0.6 1" group="1"/>'
    )
    return xml.replace("</worldbody>", "  " + "\n    ".join(geoms) + "\n  </worldbody>", 1)


class Dresser:
    """Per-vineyard and per-image appearance of a decorated model (see :func:`decorate_xml`):
    procedural textures, the colour of each part, the season's leaf density and size."""

    def __init__(self, model: Any, rng: np.random.Generator, look: Appearance) -> None:
        self.model = model
        self.look = look
        m = model
        gt = m.geom_type
        size = m.geom_size
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) or "" for i in range(m.ngeom)]
        ell, cap, box = (
            (gt == mujoco.mjtGeom.mjGEOM_ELLIPSOID),
            (gt == mujoco.mjtGeom.mjGEOM_CAPSULE),
            (gt == mujoco.mjtGeom.mjGEOM_BOX),
        )
        named = np.array([n.startswith("rt_") for n in names])
        self.part: dict[str, np.ndarray] = {
            "leaf": np.flatnonzero(ell & ~named & (size[:, 2] < 0.1) & (size[:, 0] < 0.15)),
            "weed": np.flatnonzero(
                (ell & ~named & ~((size[:, 2] < 0.1) & (size[:, 0] < 0.15)))
                | np.array([n.startswith("rt_weed") for n in names])
            ),
            "wood": np.flatnonzero(cap & ~named & (size[:, 0] > 0.008) & (size[:, 0] < 0.07)),
            "post": np.flatnonzero(box & ~named & (size[:, 0] < 0.06)),
            "far": np.flatnonzero(box & ~named & (size[:, 0] > 1.0)),
            "stone": np.flatnonzero(np.array([n.startswith("rt_stone") for n in names])),
            "track": np.flatnonzero(np.array([n.startswith("rt_track") for n in names])),
            "prop": np.flatnonzero(np.array([n.startswith("rt_end") for n in names])),
        }
        self.wall = names.index("rt_ood_wall")
        self.person = names.index("rt_ood_person")
        self._dress(rng)
        self.base_rgba = m.geom_rgba.copy()

    def _tex(self, name: str) -> tuple[int, int, int, int]:
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_TEXTURE, name)
        return (
            int(self.model.tex_adr[i]),
            int(self.model.tex_width[i]),
            int(self.model.tex_height[i]),
            int(self.model.tex_nchannel[i]),
        )

    def _write_tex(self, name: str, rgb: np.ndarray) -> None:
        adr, w, h, c = self._tex(name)
        assert c == 3 and rgb.shape == (h, w, 3), (name, rgb.shape, (h, w, c))
        self.model.tex_data[adr : adr + w * h * 3] = rgb.reshape(-1)

    def _recolour(self, idx: np.ndarray, colour: Sequence[float], spread: float = 1.0) -> None:
        """Give the geoms ``idx`` the colour, keeping each one's relative shade."""
        if idx.size == 0:
            return
        rgba = self.model.geom_rgba[idx, :3]
        rel = rgba / np.maximum(rgba.mean(axis=0, keepdims=True), 1e-3)
        rel = 1.0 + (rel - 1.0) * spread
        self.model.geom_rgba[idx, :3] = np.clip(rel * np.asarray(colour)[None], 0.0, 1.0)

    def _dress(self, rng: np.random.Generator) -> None:
        m, look, part = self.model, self.look, self.part
        # Season: the share of leaf clusters kept (the rest sink below the ground) and size.
        leaves = part["leaf"]
        keep = float(rng.uniform(*look.leaf_keep))
        drop = leaves[rng.random(leaves.size) > keep]
        m.geom_pos[drop, 2] -= 100.0
        m.geom_size[leaves] *= rng.uniform(*look.leaf_scale) * np.asarray(
            [1.0, 1.0, rng.uniform(0.6, 1.4)]
        )
        self._recolour(leaves, _hsv_range(rng, look.leaf_hue_deg, (0.3, 0.9), (0.2, 0.7)), 1.5)
        grass = _hsv_range(rng, (35, 130), (0.25, 0.8), (0.2, 0.65))
        self._recolour(part["weed"], grass, 1.5)
        self._recolour(part["wood"], _hsv_range(rng, (10, 45), (0.2, 0.7), (0.12, 0.5)))
        self._recolour(part["post"], _hsv_range(rng, (0, 360), (0.0, 0.4), (0.25, 0.85)))
        self._recolour(part["far"], _hsv_range(rng, (30, 150), (0.1, 0.7), (0.08, 0.5)))
        soil = _hsv_range(rng, look.soil_hue_deg, (0.1, 0.65), (0.25, 0.8))
        self._recolour(part["stone"], soil, 2.0)
        self._recolour(part["track"], tuple(0.8 * c for c in soil), 0.0)
        if look.textures:
            s = look.texture_px
            for k in _SLOTS:
                c = float(rng.uniform(*look.contrast))
                self._write_tex(f"rt_{k}", shade_texture(rng, s, c, int(rng.integers(2, 8))))
            mat = {k: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_MATERIAL, f"rt_{k}") for k in _SLOTS}
            for part_name, slot in (
                ("leaf", "leaf"),
                ("weed", "weed"),
                ("wood", "wood"),
                ("post", "post"),
                ("far", "prop"),
                ("stone", "prop"),
                ("track", "weed"),
                ("prop", "prop"),
            ):
                m.geom_matid[part[part_name]] = mat[slot]
            m.geom_matid[self.wall] = mat["wall"]
            m.geom_matid[self.person] = mat["prop"]
            d = [c * float(rng.uniform(0.5, 0.85)) for c in soil]  # one draw per channel
            dark = (d[0], d[1], d[2])
            share = float(rng.uniform(0.0, 0.8)) if rng.random() < 0.7 else 0.0
            adr, w, h, _ = self._tex("soil")
            self._write_tex("soil", ground_texture(rng, w, soil, dark, grass, share))
            sky_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TEXTURE, "sky")
            sa, sw, sh = int(m.tex_adr[sky_id]), int(m.tex_width[sky_id]), int(m.tex_height[sky_id])
            sky = m.tex_data[sa : sa + sw * sh * 3].reshape(sh, sw, 3).astype(np.float32)
            tint = np.asarray(_hsv_range(rng, (180, 260), (0.0, 0.6), (0.7, 1.0)), np.float32)
            tint = tint / max(float(tint.mean()), 1e-3) * float(rng.uniform(0.8, 1.15))
            cover = float(rng.uniform(0.0, 0.9))
            # Cloud noise per cube face (the six faces are stacked vertically).
            clouds = np.concatenate(
                [value_noise(rng, (sw, sw), octaves=4, base_cells=3) for _ in range(sh // sw)]
            )
            cut = float(np.quantile(clouds, 1.0 - cover)) if cover > 0 else 2.0
            cmask = np.clip((clouds - cut) * 5.0, 0.0, 1.0)[..., None]
            grey = float(rng.uniform(180, 250))
            sky = (1.0 - cmask) * sky * tint + cmask * grey
            m.tex_data[sa : sa + sw * sh * 3] = np.clip(sky, 0, 255).astype(np.uint8).reshape(-1)
            m.mat_rgba[:] = 1.0

    def frame(self, rng: np.random.Generator) -> None:
        """Per image: every part's colour scaled by its own gain (+-frame_jitter)."""
        j = self.look.frame_jitter
        self.model.geom_rgba[:] = self.base_rgba
        for idx in self.part.values():
            if idx.size:
                gain = rng.uniform(1.0 - j, 1.0 + j, 3)
                self.model.geom_rgba[idx, :3] = np.clip(self.base_rgba[idx, :3] * gain, 0, 1)

    def place_props(
        self, cam: RgbdCamera, pose: CameraPose, kind: str, rng: np.random.Generator
    ) -> None:
        """Put the wall or the person in front of the camera (``kind``), or hide both."""
        data = cam.data
        for g in (self.wall, self.person):
            data.geom_xpos[g] = (-500.0, 0.0, -50.0)
        if kind not in ("wall", "person"):
            return
        fwd = -pose.axes()[:, 2]
        flat = np.array([fwd[0], fwd[1], 0.0])
        flat /= max(float(np.linalg.norm(flat)), 1e-6)
        dist = float(rng.uniform(0.4, 1.2)) if kind == "person" else float(rng.uniform(0.3, 1.5))
        at = pose.position() + dist * flat
        g = self.wall if kind == "wall" else self.person
        if kind == "person":
            self.model.geom_rgba[g, :3] = _hsv_range(rng, (0, 360), (0.0, 0.8), (0.15, 0.9))
            at[2] = pose.z
        else:
            self.model.geom_rgba[g, :3] = _hsv_range(rng, (0, 360), (0.0, 0.5), (0.3, 0.95))
        yaw = math.atan2(flat[1], flat[0])
        c, s = math.cos(yaw), math.sin(yaw)
        data.geom_xpos[g] = at
        data.geom_xmat[g] = np.array([c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0])


def _ood_frame(
    cam: RgbdCamera,
    vy: Vineyard,
    dresser: Dresser,
    rng: np.random.Generator,
    rand: Randomization,
    kind: str,
    size_hw: tuple[int, int],
) -> np.ndarray:
    """One frame with no row to follow: the open headland beyond the row end, a wall or a
    person filling the view, the sky, or a noise texture."""
    if kind == "noise":
        return random_texture_image(rng, *size_hw)
    _random_sun(cam, rng)
    dresser.frame(rng)
    yaw_deg = float(rng.uniform(-60.0, 60.0))
    pose, _ = _sample_pose(vy, rng, yaw_deg, rand)
    if kind == "headland":  # beyond the row end, looking away from the rows
        x = vy.length_m + float(rng.uniform(1.0, 8.0))
        heading = float(vy.centerline_heading(vy.length_m))
        pose = CameraPose(
            x,
            float(vy.centerline_y(vy.length_m)) + float(rng.uniform(-4.0, 4.0)),
            vy.ground_z(vy.length_m) + pose.z - vy.ground_z(pose.x),
            heading + math.radians(float(rng.uniform(-70.0, 70.0))),
            pose.pitch,
            pose.roll,
        )
    elif kind == "sky":
        pitch = math.radians(float(rng.uniform(40.0, 75.0)))
        pose = CameraPose(pose.x, pose.y, pose.z, pose.yaw, pitch, pose.roll)
    dresser.place_props(cam, pose, kind, rng)
    rgb, _ = cam.render(pose)
    return rgb


def camera_with_hfov(camera: CameraConfig | None, hfov_deg: float) -> CameraConfig:
    """``camera`` (default: the D435i) with its colour stream's focal length set for a
    horizontal field of view of ``hfov_deg`` (square pixels, principal point kept)."""
    from dataclasses import replace

    base = camera or CameraConfig()
    fx = base.color.width / 2.0 / math.tan(math.radians(hfov_deg) / 2.0)
    return replace(base, color=replace(base.color, fx=fx, fy=fx))


def degrade(rgb: np.ndarray, rng: np.random.Generator, cfg: Randomization) -> np.ndarray:
    """Blur (defocus or motion), sensor noise and JPEG, each drawn per image."""
    out: np.ndarray = rgb
    if rng.random() < cfg.blur_share:
        if rng.random() < 0.5:
            sigma = float(rng.uniform(0.5, 1.8))
            out = cv2.GaussianBlur(out, (0, 0), sigma)
        else:
            k = int(rng.integers(3, 8))
            kernel: np.ndarray = np.zeros((k, k), np.float32)
            kernel[k // 2, :] = 1.0 / k
            rot = cv2.getRotationMatrix2D((k / 2 - 0.5, k / 2 - 0.5), float(rng.uniform(0, 180)), 1)
            kernel = cv2.warpAffine(kernel, rot, (k, k))
            kernel = (kernel / max(float(kernel.sum()), 1e-6)).astype(np.float32)
            out = cv2.filter2D(out, -1, kernel)
    sd = float(rng.uniform(*cfg.noise_sd))
    if sd > 0:
        noisy = out.astype(np.float32) + rng.normal(0.0, sd, out.shape).astype(np.float32)
        out = np.clip(noisy, 0, 255).astype(np.uint8)
    if rng.random() < cfg.jpeg_share:
        quality = int(rng.integers(25, 95))
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, quality])
        decoded = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if ok else None
        if decoded is not None:
            out = decoded
    return np.ascontiguousarray(out)


def _sample_pose(
    vy: Vineyard,
    rng: np.random.Generator,
    yaw_rel_deg: float,
    rand: Randomization | None = None,
) -> tuple[CameraPose, dict[str, float]]:
    x = float(rng.uniform(0.5, vy.length_m - 3.0))
    margin = vy.spacing_m / 2 - 0.45
    offset = float(rng.uniform(-margin, margin))
    heading = float(vy.centerline_heading(x))
    y = float(vy.centerline_y(x)) + offset / math.cos(heading)
    if rand is None:  # the classic draw, kept as it was (the old data path reproduces)
        height = float(rng.uniform(0.35, 0.7))
        pitch = math.radians(float(rng.uniform(-10.0, 5.0)))
        roll = math.radians(float(rng.normal(0.0, 2.0)))
    else:
        height = float(rng.uniform(*rand.height_m))
        pitch = math.radians(float(rng.uniform(*rand.pitch_deg)))
        roll = math.radians(float(rng.uniform(*rand.roll_deg)))
    pose = CameraPose(
        x, y, vy.ground_z(x) + height, heading + math.radians(yaw_rel_deg), pitch, roll
    )
    return pose, {"x": x, "offset": offset}


def _random_sun(cam: RgbdCamera, rng: np.random.Generator) -> None:
    az = rng.uniform(0, 2 * math.pi)
    el = rng.uniform(math.radians(15), math.radians(80))
    direction = (-math.cos(el) * math.cos(az), -math.cos(el) * math.sin(az), -math.sin(el))
    cam.set_light(
        direction, diffuse=float(rng.uniform(0.45, 0.95)), ambient=float(rng.uniform(0.15, 0.4))
    )


def generate_dataset(
    out_dir: str | Path,
    n: int,
    presets: Sequence[str] | None = None,
    seed: int = 0,
    size: tuple[int, int] = (224, 224),
    *,
    frames_per_vineyard: int = 60,
    append: bool = False,
    camera: CameraConfig | None = None,
    sensor: SensorConfig | None = None,
    yaw: YawRanges | ContinuousYaw | None = None,
    style: str = "classic",
    ood_share: float = 0.0,
    progress: bool = True,
) -> list[Sample]:
    """Render ``n`` labelled frames (balanced over classes and presets) into ``out_dir``.

    ``size`` is (height, width). ``style`` classic renders the paper's frames (yaw ranges of
    :class:`YawRanges`); randomized renders continuous yaw (:class:`ContinuousYaw`, unless
    ``yaw`` is given) with :class:`Randomization`'s field of view, mount, blur, noise and JPEG,
    its domain named ``PRESET-rand``, and :class:`Appearance`'s textures, colours, leaves,
    lane clutter and row-end objects. The manifest's yaw_deg is the ground truth (REP 103: > 0
    the camera turned left). ``ood_share`` (randomized only) adds round(share x n) frames with
    no row in view (:data:`OOD_KINDS`, in ``ood/``, source ``ood``, domain ``ood-KIND``, label
    ``center`` as a placeholder: training gives them a uniform target). Returns the new
    samples, also written to the manifest.
    """
    if style not in STYLES:
        raise ConfigError(f"unknown style {style!r} (known: {', '.join(STYLES)})")
    names = list(PRESETS) if presets is None else list(presets)
    unknown = [p for p in names if p not in PRESETS]
    if unknown:
        raise ConfigError(f"unknown vineyard preset {unknown[0]!r} (known: {', '.join(PRESETS)})")
    if not names:
        raise ConfigError("no vineyard presets given")
    if n < 1:
        raise ConfigError(f"n must be at least 1, got {n}")
    if frames_per_vineyard < 1:
        raise ConfigError(f"frames_per_vineyard must be at least 1, got {frames_per_vineyard}")
    if not 0.0 <= ood_share <= 1.0:
        raise ConfigError(f"ood_share must be in [0, 1], got {ood_share}")
    if ood_share > 0 and style != "randomized":
        raise ConfigError("out-of-distribution frames need --style randomized")
    h, w = int(size[0]), int(size[1])
    if h < 16 or w < 16 or h > 1080 or w > 1920:
        raise ConfigError(f"size must be (height, width) between 16 and 1920 pixels, got {size}")
    root = Path(out_dir)
    if (root / MANIFEST).exists() and not append:
        raise FileExistsError(
            f"{root / MANIFEST} already exists: choose an empty folder or pass append=True"
        )
    for label in LABELS:
        (root / label).mkdir(parents=True, exist_ok=True)
    n_ood = round(ood_share * n)
    if n_ood:
        (root / OOD_DIR).mkdir(parents=True, exist_ok=True)
    sensor = sensor or SensorConfig()
    rand = Randomization() if style == "randomized" else None
    yaw = yaw or (YawRanges() if rand is None else ContinuousYaw())
    rng = np.random.default_rng(seed)
    # Balanced classes: a shuffled label sequence; vineyards cycle through the presets.
    labels = [LABELS[i % 3] for i in range(n)]
    rng.shuffle(labels)
    samples: list[Sample] = []
    n_vineyards = math.ceil(n / frames_per_vineyard)
    # OOD frames spread over the vineyards: vineyard v renders ood_at[v] of them after its own.
    ood_at = np.bincount(np.arange(n_ood) % n_vineyards, minlength=n_vineyards)
    bar = tqdm(total=n + n_ood, desc="sim frames", unit="frame", disable=not progress)
    n_done_ood = 0

    def write(rel: str, rgb: np.ndarray) -> None:
        ok = cv2.imwrite(
            str(root / rel), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 1]
        )
        if not ok:
            raise OSError(f"{root / rel}: could not write the image")
        bar.update(1)

    try:
        for v in range(n_vineyards):
            preset = names[v % len(names)]
            vy_seed = int(rng.integers(0, 2**31 - 1))
            vy = generate(
                preset, vy_seed, length_m=float(rng.uniform(15.0, 40.0)), offscreen=(w, h)
            )
            dresser: Dresser | None = None
            if rand is not None:
                model = mujoco.MjModel.from_xml_string(decorate_xml(vy, rng, rand.look))
                dresser = Dresser(model, rng, rand.look)
            else:
                model = mujoco.MjModel.from_xml_string(vy.xml)
            cam_cfg = camera
            if rand is not None:
                cam_cfg = camera_with_hfov(camera, float(rng.uniform(*rand.hfov_deg)))
            domain = preset if rand is None else f"{preset}-rand"
            with RgbdCamera(model, cam_cfg, color_size=(w, h), depth=False) as cam:
                for i in range(v * frames_per_vineyard, min(n, (v + 1) * frames_per_vineyard)):
                    label = labels[i]
                    yaw_deg = round(yaw.draw(label, rng), 3)  # as the manifest stores it
                    pose, _ = _sample_pose(vy, rng, yaw_deg, rand)
                    _random_sun(cam, rng)
                    if dresser is not None:
                        dresser.frame(rng)
                        dresser.place_props(cam, pose, "none", rng)
                    rgb, _ = cam.render(pose)
                    rgb = apply_rgb(rgb, rng, sensor, ColorJitter.draw(rng, sensor))
                    if rand is not None:
                        rgb = degrade(rgb, rng, rand)
                    rel = f"{label}/sim_{seed}_{i:06d}.png"
                    write(rel, rgb)
                    samples.append(
                        Sample(path=rel, label=label, source="sim", domain=domain, yaw_deg=yaw_deg)
                    )
                for _ in range(int(ood_at[v])):
                    assert dresser is not None and rand is not None
                    kind = OOD_KINDS[n_done_ood % len(OOD_KINDS)]
                    rgb = _ood_frame(cam, vy, dresser, rng, rand, kind, (h, w))
                    rgb = apply_rgb(rgb, rng, sensor, ColorJitter.draw(rng, sensor))
                    rgb = degrade(rgb, rng, rand)
                    rel = f"{OOD_DIR}/ood_{seed}_{n_done_ood:06d}.png"
                    write(rel, rgb)
                    samples.append(
                        Sample(path=rel, label="center", source=OOD_SOURCE, domain=f"ood-{kind}")
                    )
                    n_done_ood += 1
    finally:
        bar.close()
    if append:
        append_manifest(root, samples)
    else:
        write_manifest(root, samples)
    return samples
