"""Choose MuJoCo's offscreen OpenGL backend before ``mujoco`` is imported.

EGL with Mesa's software rasteriser works headless on the CPU; OSMesa is the fallback.
Import this module before ``mujoco`` everywhere in :mod:`vinenav.sim`.
"""

from __future__ import annotations

import ctypes.util
import os


def _default_backend() -> str:
    if ctypes.util.find_library("EGL") is not None:
        return "egl"
    return "osmesa"


# An empty MUJOCO_GL (e.g. `MUJOCO_GL= vinenav sim`) counts as unset: MuJoCo would otherwise
# try GLFW, which has no display here, and fail with an OpenGL error.
if not os.environ.get("MUJOCO_GL", "").strip():
    os.environ["MUJOCO_GL"] = _default_backend()
if os.environ["MUJOCO_GL"] == "osmesa":
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

BACKEND = os.environ["MUJOCO_GL"]
