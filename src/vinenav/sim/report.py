"""The ``vinenav sim --report`` folder: trajectories over the rows, lateral error against
distance, the row-end estimate against the truth, and an animated colour | depth overlay of
the first episode."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.sim.wrappers import EpisodeLog
from vinenav.viz.figure import figure

_KIND_STYLE = {0: ("#3a7d2c", 6, "canopy"), 1: ("#6b4423", 10, "trunk"), 2: ("#7f7f7f", 14, "post")}
_OUTCOME_MARK = {
    "row_end": "o",
    "collision": "X",
    "obstacle_stop": "s",
    "stalled": "v",
    "timeout": "^",
}


def plot_trajectories(logs: list[EpisodeLog], path: Path, max_panels: int = 4) -> Path:
    """Top-down view of the first episodes, each over its own vineyard's geometry."""
    from matplotlib.patches import Circle

    shown = logs[:max_panels]
    size_in = (12, 2.6 * len(shown))
    with figure(path, len(shown), 1, figsize=size_in, squeeze=False) as (_, axes):
        for ax, log in zip(axes[:, 0], shown, strict=True):
            g = log.geometry
            circles, kinds = g["circles"], g["kinds"]
            lane = g["spacing_m"] * 1.6
            cl = g["centerline"]
            for kind, (colour, size, label) in _KIND_STYLE.items():
                sel = kinds == kind
                sel &= np.abs(circles[:, 1] - np.interp(circles[:, 0], cl[:, 0], cl[:, 1])) < lane
                ax.scatter(
                    circles[sel, 0], circles[sel, 1], s=size, c=colour, alpha=0.5, lw=0, label=label
                )
            ax.plot(cl[:, 0], cl[:, 1], "k--", lw=0.8, label="lane centre")
            for kind, ox, oy, size in g["obstacles"]:
                ax.add_patch(Circle((ox, oy), max(size[0], size[1]), color="red", alpha=0.8))
                ax.annotate(kind, (ox, oy + 0.35), ha="center", color="red", fontsize=8)
            x, y = log.column("x"), log.column("y")
            ax.plot(x, y, color="#1f5fbf", lw=1.8, label="robot")
            ax.plot(x[-1], y[-1], _OUTCOME_MARK.get(log.outcome, "o"), color="#1f5fbf", ms=8)
            ax.set_xlim(-1.0, log.length_m + 1.0)
            ax.set_ylim(float(cl[:, 1].min()) - lane, float(cl[:, 1].max()) + lane)
            ax.set_aspect("equal")
            ax.set_ylabel("y (m)")
            ax.set_title(
                f"episode {log.index} (seed {log.seed}, {log.vineyard}): {log.outcome}", fontsize=9
            )
        axes[-1, 0].set_xlabel("x along the row (m)")
        axes[0, 0].legend(loc="upper right", fontsize=7, ncol=5)
    return path


def plot_lateral(logs: list[EpisodeLog], path: Path) -> Path:
    """Lateral offset from the lane centre against the distance driven, every episode."""
    with figure(path, 2, 1, figsize=(9, 6), sharex=True) as (_, (ax1, ax2)):
        for log in logs:
            d = log.column("x") - log.column("x")[0]
            ax1.plot(d, log.column("lateral"), lw=1.0, alpha=0.8)
            ax2.plot(d, np.degrees(log.column("heading")), lw=1.0, alpha=0.8)
        for ax in (ax1, ax2):
            ax.axhline(0.0, color="k", lw=0.6)
            ax.grid(alpha=0.3)
        ax1.axhspan(-0.1, 0.1, color="green", alpha=0.08, label="+-0.10 m")
        ax1.set_ylabel("lateral offset (m, left +)")
        ax1.legend(loc="upper right", fontsize=8)
        ax2.set_ylabel("heading error (deg)")
        ax2.set_xlabel("distance driven (m)")
        ax1.set_title(f"{len(logs)} episodes")
    return path


def plot_row_end(logs: list[EpisodeLog], path: Path) -> Path:
    """The planner's row-end estimate against the true distance to the canopy end, every
    episode, with the frame on which the row end was declared marked."""
    from vinenav.sim.evaluate import row_end_truth

    with figure(path, 1, 1, figsize=(7, 6)) as (_, ax):
        top = 0.0
        for log in logs:
            truth, est, event = row_end_truth(log)
            (line,) = ax.plot(truth, est, ".", ms=3, alpha=0.6)
            ax.plot(truth[event], est[event], "*", ms=12, color=line.get_color(), mec="k")
            top = max(top, float(np.nanmax(est, initial=0.0)))
        top = max(top, 1.0) + 0.5
        ax.plot([0, top], [0, top], "k-", lw=0.6, label="estimate = truth")
        ax.set_xlim(top, 0.0)  # driving towards the end: the truth shrinks left to right
        ax.set_ylim(0.0, top)
        ax.grid(alpha=0.3)
        ax.set_xlabel("true distance to the canopy end (m)")
        ax.set_ylabel("row-end estimate (m)")
        ax.set_title(f"{len(logs)} episodes; * = row end declared")
        ax.legend(loc="upper left", fontsize=8)
    return path


def write_animation(frames: list[np.ndarray], path: Path, fps: float) -> Path | None:
    """An animated GIF of overlay frames (RGB); None when there are none."""
    if not frames:
        return None
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    images[0].save(
        path, save_all=True, append_images=images[1:], duration=int(round(1000 / fps)), loop=0
    )
    return path


#: The files :func:`write_report` writes into its folder.
REPORT_FILES = ("trajectories.png", "lateral.png", "row_end.png", "overlay.gif", "summary.json")


def write_report(
    logs: list[EpisodeLog], summary: dict[str, Any], out_dir: str | Path, fps: float
) -> Path:
    """All report files into ``out_dir``; returns the folder."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plot_trajectories(logs, out / "trajectories.png")
    plot_lateral(logs, out / "lateral.png")
    plot_row_end(logs, out / "row_end.png")
    write_animation(logs[0].frames if logs else [], out / "overlay.gif", fps)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return out


_PHASE_COLOUR = {
    "follow_row": "#1f5fbf",
    "row_end": "#8e44ad",
    "exit": "#e67e22",
    "turn": "#d62728",
    "enter": "#2ca02c",
    "done": "#000000",
    "stopped": "#000000",
    "": "#7f7f7f",
}


def plot_block(logs: list[EpisodeLog], path: Path, max_panels: int = 2) -> Path:
    """Top view of whole block runs: every row of the block, the headland fences, and the
    robot's path coloured by the block phase."""
    shown = logs[:max_panels]
    with figure(path, len(shown), 1, figsize=(11, 6.0 * len(shown)), squeeze=False) as (_, axes):
        for ax, log in zip(axes[:, 0], shown, strict=True):
            g = log.geometry
            circles, kinds = g["circles"], g["kinds"]
            for kind, (colour, size, label) in _KIND_STYLE.items():
                sel = kinds == kind
                ax.scatter(
                    circles[sel, 0],
                    circles[sel, 1],
                    s=size / 3,
                    c=colour,
                    alpha=0.4,
                    lw=0,
                    label=label,
                )
            x, y = log.column("x"), log.column("y")
            phases = [*log.phases, log.phases[-1] if log.phases else ""]
            for phase, colour in _PHASE_COLOUR.items():
                sel = np.array([p == phase for p in phases])
                if sel.any() and phase:
                    ax.scatter(x[sel], y[sel], s=3, c=colour, label=phase)
            ax.plot(x, y, color="#555555", lw=0.5)
            ax.plot(x[-1], y[-1], _OUTCOME_MARK.get(log.outcome, "o"), color="k", ms=9)
            ax.set_aspect("equal")
            ax.set_xlabel("x along the rows (m)")
            ax.set_ylabel("y (m)")
            ax.set_title(
                f"episode {log.index} (seed {log.seed}, {log.vineyard}): {log.outcome}, "
                f"rows done {log.rows_done}",
                fontsize=9,
            )
        axes[0, 0].legend(loc="upper right", fontsize=7, ncol=4, markerscale=3)
    return path


#: The files :func:`write_block_report` writes into its folder.
BLOCK_REPORT_FILES = ("block.png", "overlay.gif", "summary.json")


def write_block_report(
    logs: list[EpisodeLog], summary: dict[str, Any], out_dir: str | Path, fps: float
) -> Path:
    """The block run's report: the top view, the first episode's animation, the figures."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plot_block(logs, out / "block.png")
    write_animation(logs[0].frames if logs else [], out / "overlay.gif", fps)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return out
