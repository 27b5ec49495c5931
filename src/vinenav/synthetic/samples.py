"""A fixed set of synthetic row frames on disk: ``vinenav samples OUT_DIR``.

Writes ``NAME_depth.png`` (16-bit, mm) and ``NAME_rgb.png`` for the cases the detector must
handle, so that ``vinenav window OUT_DIR/*_depth.png --overlay DIR`` shows them without a
script (the README's detector pictures are made this way).
"""

from __future__ import annotations

from pathlib import Path

import cv2

from vinenav.core.camera import Intrinsics, frame_intrinsics
from vinenav.core.settings import VinenavConfig
from vinenav.io.outputs import write_bytes
from vinenav.synthetic.scenes import RowScene, render
from vinenav.viz.overlay import write_rgb

_BASE = RowScene(noise_k=0.01, invalid_fraction=0.02)

#: name -> scene; names sort in the order the pictures are meant to be read.
SAMPLES: dict[str, RowScene] = {
    "a_centred": _BASE,
    "b_offset_yawed": _BASE.with_(lateral_offset_m=0.3, yaw_deg=-15.0),
    "c_sky_far_offset": _BASE.with_(sky="far", lateral_offset_m=0.35),
    "d_canopy_gap": _BASE.with_(sky="far", hole_boxes=((1, 0.8, 2.5, 0.0, 2.0),)),
    "e_row_end_60m": _BASE.with_(row_end_m=60.0, beyond="far", yaw_deg=8.0),
    "f_holes_noise": _BASE.with_(holes=8, noise_k=0.02, invalid_fraction=0.05),
    "g_washout": _BASE.with_(washout=0.8),
    "h_obstacle": _BASE.with_(obstacle_m=(0.1, 0.7, 0.4, 1.0)),
}


def output_paths(out_dir: str | Path) -> list[Path]:
    """Every PNG :func:`write_samples` writes into ``out_dir``."""
    out = Path(out_dir)
    return [out / f"{name}_{kind}.png" for name in SAMPLES for kind in ("depth", "rgb")]


def write_samples(out_dir: str | Path, intr: Intrinsics | None = None, seed: int = 0) -> list[Path]:
    """Write every sample; returns the depth PNG paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # The frames the default config describes (depth aligned to colour): the metric obstacle
    # check back-projects with these intrinsics.
    intr = frame_intrinsics(VinenavConfig().camera) if intr is None else intr
    paths = []
    for i, (name, scene) in enumerate(SAMPLES.items()):
        depth, rgb = render(scene, intr, seed + i)
        path = out / f"{name}_depth.png"
        ok, data = cv2.imencode(".png", depth)
        if not ok:
            raise OSError(f"{path}: could not write the image")
        # Temporary name, then rename (vinenav.io.outputs); `vinenav samples` claimed it.
        write_bytes(path, data.tobytes(), overwrite=True)
        write_rgb(out / f"{name}_rgb.png", rgb)
        paths.append(path)
    return paths


def plot_control_law(path: str | Path, width_px: int = 640) -> Path:
    """The paper's Figure 4: linear and angular velocity against d (needs matplotlib)."""
    import numpy as np

    from vinenav.core.control import control_law
    from vinenav.viz.figure import figure

    cfg = VinenavConfig().control
    d = np.linspace(-width_px / 2, width_px / 2, 321)
    lin, ang = np.array([control_law(float(x), width_px, cfg) for x in d]).T
    out = Path(path)
    with figure(out, 1, 2, figsize=(9, 3.2), constrained_layout=True, dpi=100, tight=False) as (
        fig,
        ax,
    ):
        for a, y, label in ((ax[0], lin, "linear (m/s)"), (ax[1], ang, "angular (rad/s)")):
            a.plot(d, y, color="tab:blue")
            a.axvline(0, color="grey", lw=0.5)
            a.axhline(0, color="grey", lw=0.5)
            a.set_xlabel("d = Xw - Xc (px), 640 px frame")
            a.set_ylabel(label)
            a.grid(alpha=0.3)
        ax[1].annotate(
            "row end right of centre (d > 0)\n-> angular < 0: turn right (REP 103)",
            xy=(200, float(ang[np.searchsorted(d, 200)])),
            xytext=(-150, -0.75),
            arrowprops={"arrowstyle": "->"},
            fontsize=8,
        )
        fig.suptitle("Control law (paper, equations 2 and 3): max 1 m/s, 1 rad/s", fontsize=10)
    return out
