"""The simulated RealSense D435i: colour and depth rendered by MuJoCo with given intrinsics.

MuJoCo cameras look along their -z axis with x to the right and y up. Intrinsics come in
OpenCV's convention (cx, cy from the top-left corner); MuJoCo's principal point is measured
from the image centre with the opposite sign, hence ``principalpixel = (w/2 - cx, h/2 - cy)``
(checked by the marker tests). Depth is the z distance along the optical axis, like the
RealSense's, recovered from the z-buffer with the model's explicit znear/zfar.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vinenav.sim import gl  # noqa: F401  (sets MUJOCO_GL before mujoco loads)

import mujoco  # noqa: E402  isort: skip

from vinenav.core.camera import CameraConfig, Intrinsics, scaled  # noqa: E402

#: Lateral offset of the D435i's colour imager from the depth origin (left IR imager).
COLOR_BASELINE_M = 0.015
_PIXEL_PITCH = 1.0e-5  # arbitrary sensor pitch (m); only ratios matter to MuJoCo
_HIDDEN = 5  # geom group switched off in the renderer: culled geoms go here


def camera_axes(yaw: float, pitch: float, roll: float = 0.0) -> np.ndarray:
    """World rotation of a MuJoCo camera (columns: right, up, backward).

    ``yaw`` is the heading (REP 103, 0 = +x), ``pitch`` > 0 looks up, ``roll`` > 0 tilts the
    right side down."""
    fwd = np.array(
        [math.cos(yaw) * math.cos(pitch), math.sin(yaw) * math.cos(pitch), math.sin(pitch)]
    )
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    up = np.cross(right, fwd)
    if roll:
        c, s = math.cos(roll), math.sin(roll)
        right, up = c * right - s * up, s * right + c * up
    return np.stack([right, up, -fwd], axis=1)


@dataclass(frozen=True)
class CameraPose:
    """Where the depth origin of the camera is and where it looks."""

    x: float
    y: float
    z: float
    yaw: float
    pitch: float = 0.0
    roll: float = 0.0

    def axes(self) -> np.ndarray:
        return camera_axes(self.yaw, self.pitch, self.roll)

    def position(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])


def project(pose: CameraPose, intr: Intrinsics, point: np.ndarray) -> tuple[float, float, float]:
    """Pinhole projection of a world point: (u, v, z) in OpenCV pixels and metres."""
    axes = pose.axes()
    rel = np.asarray(point, dtype=float) - pose.position()
    xc = float(rel @ axes[:, 0])
    yc_down = -float(rel @ axes[:, 1])
    z = -float(rel @ axes[:, 2])
    return intr.fx * xc / z + intr.cx, intr.fy * yc_down / z + intr.cy, z


def set_intrinsics(model: Any, cam_id: int, intr: Intrinsics) -> None:
    """Write OpenCV intrinsics into MuJoCo's camera ``cam_id`` (focal and principal point)."""
    w, h = intr.width, intr.height
    model.cam_resolution[cam_id] = (w, h)
    model.cam_sensorsize[cam_id] = (w * _PIXEL_PITCH, h * _PIXEL_PITCH)
    model.cam_intrinsic[cam_id] = (
        intr.fx * _PIXEL_PITCH,
        intr.fy * _PIXEL_PITCH,
        (w / 2.0 - intr.cx) * _PIXEL_PITCH,
        (h / 2.0 - intr.cy) * _PIXEL_PITCH,
    )


class RgbdCamera:
    """Offscreen renderer of one vineyard model as a D435i.

    ``aligned=True`` renders colour and depth in one pass from the colour camera (depth aligned
    to colour, like the authors' node); otherwise depth is rendered from the depth origin with
    the depth intrinsics and colour from 15 mm to its right. ``color_size`` (w, h) renders the
    colour image at another size with the intrinsics scaled (what a resize would give).
    Close it (or use ``with``): the OpenGL context is not freed by the garbage collector.
    """

    def __init__(
        self,
        model: Any,
        camera: CameraConfig | None = None,
        *,
        color_size: tuple[int, int] | None = None,
        depth: bool = True,
        aligned: bool | None = None,
    ) -> None:
        cfg = camera or CameraConfig()
        self.aligned = cfg.aligned if aligned is None else aligned
        self.want_depth = depth
        color = cfg.color if color_size is None else scaled(cfg.color, *color_size)
        self.color_intrinsics = color
        self.depth_intrinsics = color if self.aligned else cfg.depth
        need_w = max(color.width, self.depth_intrinsics.width if depth else 0)
        need_h = max(color.height, self.depth_intrinsics.height if depth else 0)
        off = model.vis.global_
        if need_w > off.offwidth or need_h > off.offheight:
            raise ValueError(
                f"render size {need_w}x{need_h} exceeds the model's offscreen buffer "
                f"{off.offwidth}x{off.offheight} (generate the vineyard with a larger offscreen)"
            )
        self.model = model
        self.data = mujoco.MjData(model)
        mujoco.mj_forward(model, self.data)
        self._color_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "color")
        self._depth_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "depth")
        if self._color_id < 0 or self._depth_id < 0:
            raise ValueError("the model needs cameras named 'color' and 'depth'")
        set_intrinsics(model, self._color_id, color)
        set_intrinsics(model, self._depth_id, self.depth_intrinsics)
        self._ctx = mujoco.GLContext(off.offwidth, off.offheight)
        self._ctx.make_current()
        # A scene smaller than the model would silently drop geoms: size it from the model.
        self._scene = mujoco.MjvScene(model, maxgeom=model.ngeom + 16)
        self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_50)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._opt = mujoco.MjvOption()
        self._pert = mujoco.MjvPerturb()
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        # View culling: geoms entirely behind the camera or outside the horizontal field of
        # view are moved to a hidden group each frame (llvmpipe pays for every triangle).
        self._cull_ok = (model.geom_type != mujoco.mjtGeom.mjGEOM_PLANE) & (model.geom_group == 0)
        self._geom_pos = self.data.geom_xpos.copy()
        self._geom_r = model.geom_rbound.copy() + 0.05
        half_fov = max(
            math.atan2(max(i.cx, i.width - i.cx), i.fx) for i in (color, self.depth_intrinsics)
        )
        self._cos_fov, self._sin_fov = math.cos(half_fov), math.sin(half_fov)
        self._opt.geomgroup[_HIDDEN] = 0
        extent = model.stat.extent
        self._near = model.vis.map.znear * extent
        self._far = model.vis.map.zfar * extent
        self._closed = False

    # --- rendering ----------------------------------------------------------------------
    def _cull(self, position: np.ndarray, axes: np.ndarray) -> None:
        rel = self._geom_pos - position
        fwd = rel @ -axes[:, 2]
        side = np.abs(rel @ axes[:, 0])
        r = self._geom_r
        # Outside the wedge |side| / fwd > tan(half_fov), by more than the bounding radius.
        hidden = (fwd < -r) | (side * self._cos_fov - fwd * self._sin_fov > r)
        self.model.geom_group[:] = np.where(hidden & self._cull_ok, _HIDDEN, 0)

    def _draw(self, cam_id: int, pose: CameraPose, offset_right_m: float = 0.0) -> None:
        axes = pose.axes()
        position = pose.position() + offset_right_m * axes[:, 0]
        self._cull(position, axes)
        self.data.cam_xpos[cam_id] = position
        self.data.cam_xmat[cam_id] = axes.reshape(-1)
        self._cam.fixedcamid = cam_id
        mujoco.mjv_updateScene(
            self.model,
            self.data,
            self._opt,
            self._pert,
            self._cam,
            mujoco.mjtCatBit.mjCAT_ALL,
            self._scene,
        )
        if self._scene.ngeom >= self._scene.maxgeom:
            raise RuntimeError(
                f"scene is full ({self._scene.maxgeom} geoms): geoms would be dropped"
            )

    def _read(
        self, intr: Intrinsics, rgb: bool, depth: bool
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        viewport = mujoco.MjrRect(0, 0, intr.width, intr.height)
        mujoco.mjr_render(viewport, self._scene, self._con)
        rgb_buf = np.empty((intr.height, intr.width, 3), dtype=np.uint8) if rgb else None
        z_buf = np.empty((intr.height, intr.width), dtype=np.float32) if depth else None
        mujoco.mjr_readPixels(rgb_buf, z_buf, viewport, self._con)
        out_rgb = np.ascontiguousarray(rgb_buf[::-1]) if rgb_buf is not None else None
        out_depth = None
        if z_buf is not None:
            near, far = self._near, self._far
            z = z_buf[::-1].astype(np.float64)
            out_depth = (near / (1.0 - z * (1.0 - near / far))).astype(np.float32)
            out_depth[z >= 1.0] = np.inf  # nothing drawn: sky
        return out_rgb, out_depth

    def render(self, pose: CameraPose) -> tuple[np.ndarray, np.ndarray | None]:
        """RGB (H x W x 3 uint8) and ideal depth in metres (float32, inf where nothing is hit)."""
        self._check_open()
        self._ctx.make_current()
        if self.aligned or not self.want_depth:
            self._draw(self._color_id, pose, 0.0 if self.aligned else COLOR_BASELINE_M)
            rgb, depth = self._read(self.color_intrinsics, True, self.want_depth)
        else:
            self._draw(self._depth_id, pose)
            _, depth = self._read(self.depth_intrinsics, False, True)
            self._draw(self._color_id, pose, COLOR_BASELINE_M)
            rgb, _ = self._read(self.color_intrinsics, True, False)
        assert rgb is not None
        return rgb, depth

    def set_light(
        self, direction: tuple[float, float, float], diffuse: float, ambient: float
    ) -> None:
        """Move and dim the sun (no model rebuild needed)."""
        self.data.light_xdir[0] = np.asarray(direction) / np.linalg.norm(direction)
        self.model.light_diffuse[0] = (diffuse, diffuse * 0.96, diffuse * 0.87)
        self.model.light_ambient[0] = (ambient, ambient, ambient * 1.05)

    # --- lifetime -----------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("the camera has been closed")

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._ctx.make_current()
        self._con.free()
        self._ctx.free()

    def __enter__(self) -> RgbdCamera:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()
