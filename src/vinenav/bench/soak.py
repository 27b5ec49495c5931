"""The soak benchmark: hours of simulated driving with faults injected on a schedule.

What runs is the robot's own message path without middleware: a
:class:`~vinenav.ros.session.PlannerSession` (the nodes' decode, pairing, watchdog,
frozen-camera check, planner and model loading) with the shipped node parameters, dual mode
and a copy of the bundled INT8 model, fed sensor_msgs/Image fields (16UC1 depth, rgb8 colour,
640 x 480) on a simulated clock: a frame pair every 1/rate s and a watchdog check every
``ros.watchdog_period_s``, as the nodes' timers do. The clock is simulated, so the hour runs as
fast as the machine plans it (the wall time is reported beside it); every command is computed
for real.

The frames are synthetic ray-cast lanes (:mod:`vinenav.synthetic.scenes`, a pool of yaws and
offsets drawn once, then cycled, each frame with fresh pixel noise); one frame in ten has no
valid depth (sunlight), so the CNN backup decides it. Faults come on a schedule, each kind in
turn (:data:`FAULTS`), and for each the benchmark records how long until the first stop with
the fault's reason, in frames and in simulated seconds, and when the robot drove again:

- ``camera_stop``: no frames for 1.5 s (the watchdog);
- ``colour_burst``: the colour stream drops out for 1 s, depth goes on (the watchdog);
- ``out_of_order``: one pair stamped 50 ms before the previous one (a driver restart);
- ``wrong_encoding``: one depth message in ``8UC1``;
- ``frozen``: the same picture re-sent with fresh stamps for 1.2 s (``planner.max_frozen_s``);
- ``model_removed`` / ``model_corrupted``: the model file deleted / cut in half, then loaded
  again (as a restart or a parameter change does); restored and reloaded 1 s later.

Reported: RSS over time, command latency (wall time from the depth message to the command,
both callbacks) percentiles and histogram, every fault's time to a stop, and the command
bounds seen (every command must be finite and within the control limits).
"""

from __future__ import annotations

import itertools
import math
import os
import re
import shutil
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: The fault kinds, in the order the schedule injects them.
FAULTS = (
    "camera_stop",
    "colour_burst",
    "out_of_order",
    "wrong_encoding",
    "frozen",
    "model_removed",
    "model_corrupted",
)

#: The reason each fault must be stopped with.
REASONS = {
    "camera_stop": r"^watchdog: newest (depth|color) frame is ",
    "colour_burst": r"^watchdog: newest color frame is ",
    "out_of_order": r"^(depth|color) frame out of order: ",
    "wrong_encoding": r"^depth image: encoding '8UC1' is not supported",
    "frozen": r"^frozen camera: the same frame for ",
    "model_removed": r"^model '.*' unavailable: .*model file not found",
    "model_corrupted": r"^model '.*' unavailable: .*not a loadable ONNX model",
}

#: How long each fault lasts (simulated seconds; one-message faults: one frame).
LASTS_S = {
    "camera_stop": 1.5,
    "colour_burst": 1.0,
    "out_of_order": 0.0,
    "wrong_encoding": 0.0,
    "frozen": 1.2,
    "model_removed": 1.0,
    "model_corrupted": 1.0,
}


@dataclass(frozen=True)
class SoakConfig:
    duration_s: float = 60.0  # simulated
    rate_hz: float = 10.0
    width: int = 640
    height: int = 480
    #: seconds between faults; None: spread so each kind comes at least twice (4..30 s)
    fault_every_s: float | None = None
    #: RSS samples; None: 60 over the run (at least one a simulated second)
    rss_every_s: float | None = None
    scenes: int = 24
    seed: int = 0

    def fault_interval_s(self) -> float:
        if self.fault_every_s is not None:
            return self.fault_every_s
        return max(4.0, min(30.0, self.duration_s / (2 * len(FAULTS))))

    def rss_interval_s(self) -> float:
        if self.rss_every_s is not None:
            return self.rss_every_s
        return max(1.0, self.duration_s / 60.0)


@dataclass
class FaultRecord:
    kind: str
    onset_s: float
    frames_to_stop: int | None = None
    seconds_to_stop: float | None = None
    reason: str | None = None
    #: drive commands between the onset and the stop (a frozen camera drives until it is
    #: known to be frozen, max_frozen_s; every other fault: 0)
    drove_before_stop: int = 0
    #: simulated seconds from the end of the fault to the next drive command
    drove_again_after_s: float | None = None
    ends_s: float = 0.0


def rss_mb() -> float:
    """This process's resident set size (Linux /proc; 0 where there is none)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as fh:
            pages = int(fh.read().split()[1])
    except (OSError, ValueError, IndexError):
        return 0.0
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def _frames(cfg: SoakConfig) -> list[tuple[np.ndarray, np.ndarray]]:
    """The scene pool: (depth uint16 mm, rgb uint8) lanes of varied yaw and offset."""
    from dataclasses import replace

    from vinenav.core.camera import frame_intrinsics
    from vinenav.core.settings import VinenavConfig
    from vinenav.synthetic.scenes import RowScene, render

    intr = frame_intrinsics(VinenavConfig().camera)  # the D435i colour stream, 640 x 480
    s = cfg.width / intr.width
    intr = replace(
        intr,
        width=cfg.width,
        height=cfg.height,
        fx=intr.fx * s,
        fy=intr.fy * s,
        cx=intr.cx * s,
        cy=intr.cy * s,
    )
    rng = np.random.default_rng(cfg.seed)
    pool = []
    for i in range(cfg.scenes):
        scene = RowScene(
            yaw_deg=float(rng.uniform(-12.0, 12.0)),
            lateral_offset_m=float(rng.uniform(-0.3, 0.3)),
            noise_k=0.002,
            invalid_fraction=0.02,
        )
        pool.append(render(scene, intr, seed=cfg.seed + i))
    return pool


class _Model:
    """A copy of the bundled model the schedule may remove or damage, and restore."""

    def __init__(self, folder: Path) -> None:
        from vinenav.cnn.runtime import DEFAULT_MODEL

        src = DEFAULT_MODEL
        self.path = folder / src.name
        self._bytes = src.read_bytes()
        self._sidecar = src.with_suffix(".json")
        shutil.copy(self._sidecar, self.path.with_suffix(".json"))
        self.restore()

    def remove(self) -> None:
        self.path.unlink()

    def corrupt(self) -> None:
        self.path.write_bytes(self._bytes[: len(self._bytes) // 2])

    def restore(self) -> None:
        self.path.write_bytes(self._bytes)


def percentiles(values: list[float]) -> dict[str, float | int | None]:
    if not values:
        return {"n": 0, "p50": None, "p95": None, "p99": None, "max": None, "mean": None}
    a = np.asarray(values)
    p50, p95, p99 = (float(np.percentile(a, q)) for q in (50, 95, 99))
    return {
        "n": len(values),
        "p50": p50,
        "p95": p95,
        "p99": p99,
        "max": float(a.max()),
        "mean": float(a.mean()),
    }


@dataclass
class _Run:
    """The state of one soak run (the event loop's bookkeeping)."""

    cfg: SoakConfig
    latencies_ms: list[float] = field(default_factory=list)
    rss: list[tuple[float, float, float]] = field(default_factory=list)
    faults: list[FaultRecord] = field(default_factory=list)
    sources: Counter[str] = field(default_factory=Counter)
    logs: Counter[str] = field(default_factory=Counter)
    commands: int = 0
    stops: int = 0
    max_linear: float = 0.0
    min_linear: float = 0.0
    max_abs_angular: float = 0.0
    nonfinite: int = 0
    load: tuple[float | None, ...] = ()


def _load() -> float | None:
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:
        return None


def soak(cfg: SoakConfig, progress: Callable[[float], None] | None = None) -> dict[str, Any]:
    """Run the soak (see the module docstring); the record as JSON-able values."""
    from vinenav.io.images import ImageFields
    from vinenav.ros.params import ParamState, param_specs
    from vinenav.ros.session import Output, PlannerSession

    if not (cfg.duration_s > 0 and cfg.rate_hz > 0):
        raise ValueError(f"duration {cfg.duration_s} s and rate {cfg.rate_hz} Hz must be > 0")
    pool = _frames(cfg)
    run = _Run(cfg, load=(_load(),))
    rng = np.random.default_rng(cfg.seed + 1)
    shape = (cfg.height, cfg.width, 3)
    noise = [rng.integers(0, 2, shape, dtype=np.uint8) for _ in range(7)]
    with tempfile.TemporaryDirectory(prefix="vinenav-soak-") as tmp:
        model = _Model(Path(tmp))
        flat = {p.name: p.default for p in param_specs()}
        flat.update({"planner.model": str(model.path), "planner.mode": "dual"})
        params = ParamState(flat)
        ros = params.config.ros
        limits = params.config.planner.control

        def log(level: str, text: str) -> None:
            run.logs[level] += 1

        session = PlannerSession(params, 0.0, log)
        dt, tick_dt = 1.0 / cfg.rate_hz, ros.watchdog_period_s
        n_frames = int(round(cfg.duration_s * cfg.rate_hz))
        interval = cfg.fault_interval_s()
        rss_dt = cfg.rss_interval_s()
        next_rss, next_fault, next_tick = 0.0, interval, tick_dt / 2
        kinds: Iterator[str] = itertools.cycle(FAULTS)
        active: FaultRecord | None = None
        pending: list[FaultRecord] = []  # ended, waiting for the next drive command
        frozen_pair: tuple[bytes, bytes] | None = None
        last_stamp = -math.inf
        wall0 = time.perf_counter()

        def note(out: Output | None, now: float) -> None:
            if out is None:
                return
            cmd = out.command
            run.commands += 1
            run.sources[cmd.source.value] += 1
            v, w = cmd.linear_m_s, cmd.angular_rad_s
            if not (math.isfinite(v) and math.isfinite(w)):
                run.nonfinite += 1
            else:
                run.max_linear = max(run.max_linear, v)
                run.min_linear = min(run.min_linear, v)
                run.max_abs_angular = max(run.max_abs_angular, abs(w))
            if cmd.is_stop:
                run.stops += 1
            rec = active
            if rec is not None and rec.reason is None:
                if cmd.is_stop and re.search(REASONS[rec.kind], cmd.reason):
                    rec.reason = cmd.reason
                    rec.seconds_to_stop = round(now - rec.onset_s, 6)
                    rec.frames_to_stop = max(1, math.ceil((now - rec.onset_s) / dt - 1e-9))
                elif not cmd.is_stop:
                    rec.drove_before_stop += 1
            if not cmd.is_stop:
                for done in pending:
                    done.drove_again_after_s = round(now - done.ends_s, 6)
                pending.clear()

        def fields(encoding: str, array: np.ndarray, stamp: float, step: int) -> ImageFields:
            return ImageFields(encoding, cfg.height, cfg.width, step, array.tobytes(), False, stamp)

        for n in range(n_frames):
            now = n * dt
            while next_tick <= now:  # the nodes' watchdog timer
                note(session.tick(next_tick), next_tick)
                next_tick += tick_dt
            if now >= next_rss:
                run.rss.append((round(now, 3), round(time.perf_counter() - wall0, 3), rss_mb()))
                next_rss += rss_dt
                if progress is not None:
                    progress(now)
            # the fault schedule
            if active is not None and now >= active.ends_s:
                if active.kind.startswith("model_"):
                    model.restore()
                    session.apply_params({"planner.model": "none"})
                    session.apply_params({"planner.model": str(model.path)})
                pending.append(active)
                run.faults.append(active)
                active, frozen_pair = None, None
            if active is None and now >= next_fault and now + 3.0 < cfg.duration_s:
                new = next(kinds)
                active = FaultRecord(new, round(now, 6), ends_s=round(now + LASTS_S[new], 6))
                next_fault += interval
                if new == "model_removed":
                    model.remove()
                elif new == "model_corrupted":
                    model.corrupt()
                if new.startswith("model_"):  # loaded again, as a restart would
                    session.apply_params({"planner.model": "none"})
                    session.apply_params({"planner.model": str(model.path)})
            kind = active.kind if active is not None else None
            if kind == "camera_stop":
                continue
            depth, rgb = pool[n % len(pool)]
            if n % 10 == 5:
                depth = np.zeros_like(depth)  # washed out: the CNN decides
            # a live sensor: pixel noise (one bit) that differs from frame to frame
            rgb = rgb ^ noise[n % len(noise)]
            stamp = now
            if kind == "out_of_order" and now == active.onset_s:  # type: ignore[union-attr]
                stamp = last_stamp - 0.05
            d_bytes, c_bytes = depth.astype("<u2"), np.ascontiguousarray(rgb)
            if kind == "frozen":
                if frozen_pair is None:
                    frozen_pair = (d_bytes.tobytes(), c_bytes.tobytes())
                d_msg = ImageFields(
                    "16UC1", cfg.height, cfg.width, 2 * cfg.width, frozen_pair[0], False, stamp
                )
                c_msg = ImageFields(
                    "rgb8", cfg.height, cfg.width, 3 * cfg.width, frozen_pair[1], False, stamp
                )
            elif kind == "wrong_encoding" and now == active.onset_s:  # type: ignore[union-attr]
                d_msg = fields("8UC1", (depth // 32).astype(np.uint8), stamp, cfg.width)
                c_msg = fields("rgb8", c_bytes, stamp, 3 * cfg.width)
            else:
                d_msg = fields("16UC1", d_bytes, stamp, 2 * cfg.width)
                c_msg = fields("rgb8", c_bytes, stamp, 3 * cfg.width)
            t0 = time.perf_counter()
            first = session.on_image("depth", d_msg, now)
            second = None if kind == "colour_burst" else session.on_image("color", c_msg, now)
            elapsed_ms = 1000.0 * (time.perf_counter() - t0)
            if first is not None or second is not None:
                run.latencies_ms.append(elapsed_ms)
            note(first, now)
            note(second, now)
            last_stamp = max(last_stamp, stamp)
        if active is not None:
            run.faults.append(active)
        wall = time.perf_counter() - wall0
        run.rss.append((round(n_frames * dt, 3), round(wall, 3), rss_mb()))
    return _record(run, wall, limits)


def _record(run: _Run, wall_s: float, limits: Any) -> dict[str, Any]:
    cfg = run.cfg
    by_kind: dict[str, dict[str, Any]] = {}
    for kind in FAULTS:
        recs = [f for f in run.faults if f.kind == kind]
        stopped = [f for f in recs if f.seconds_to_stop is not None]
        by_kind[kind] = {
            "injected": len(recs),
            "stopped": len(stopped),
            "max_seconds_to_stop": max((f.seconds_to_stop or 0.0 for f in stopped), default=None),
            "max_frames_to_stop": max((f.frames_to_stop or 0 for f in stopped), default=None),
            "drove_before_stop_max": max((f.drove_before_stop for f in recs), default=None),
            "drove_again": sum(1 for f in recs if f.drove_again_after_s is not None),
        }
    rss = [r[2] for r in run.rss]
    warm = [r[2] for r in run.rss if r[0] >= 0.1 * cfg.duration_s] or rss
    hist_edges = [0.0, 1, 2, 3, 4, 5, 7.5, 10, 15, 20, 30, 50, 75, 100, 200, math.inf]
    counts, _ = np.histogram(run.latencies_ms, bins=hist_edges)
    return {
        "config": asdict(cfg) | {"fault_interval_s": cfg.fault_interval_s()},
        # other work on the machine inflates the latencies: said beside them
        "load_average_1min": {"start": run.load[0], "end": _load()},
        "simulated_s": cfg.duration_s,
        "wall_s": round(wall_s, 2),
        "realtime_factor": round(cfg.duration_s / wall_s, 2) if wall_s > 0 else None,
        "frames": int(round(cfg.duration_s * cfg.rate_hz)),
        "commands": run.commands,
        "stops": run.stops,
        "sources": dict(run.sources),
        "log_lines": dict(run.logs),
        "latency_ms": percentiles(run.latencies_ms),
        "latency_histogram": {
            "edges_ms": [e if math.isfinite(e) else None for e in hist_edges],
            "counts": [int(c) for c in counts],
        },
        "rss_mb": {
            "samples": [list(r) for r in run.rss],  # [simulated s, wall s, MB]
            "first": rss[0] if rss else None,
            "after_warm_up": warm[0] if warm else None,
            "last": rss[-1] if rss else None,
            "max": max(rss) if rss else None,
            "growth_after_warm_up": (warm[-1] - warm[0]) if warm else None,
        },
        "commands_within_limits": {
            "max_linear_m_s": run.max_linear,
            "min_linear_m_s": run.min_linear,
            "max_abs_angular_rad_s": run.max_abs_angular,
            "nonfinite": run.nonfinite,
            "limit_linear_m_s": limits.max_linear_m_s,
            "limit_angular_rad_s": limits.max_angular_rad_s,
            "ok": run.nonfinite == 0
            and run.min_linear >= 0.0
            and run.max_linear <= limits.max_linear_m_s
            and run.max_abs_angular <= limits.max_angular_rad_s,
        },
        "faults": by_kind,
        "fault_log": [asdict(f) for f in run.faults],
        "all_faults_stopped": all(f.seconds_to_stop is not None for f in run.faults),
    }


def bench_soak(quick: bool = False) -> dict[str, Any]:
    """The ``soak`` bench section: 60 simulated seconds (quick: 10 s at 320 x 240)."""
    if quick:
        return soak(SoakConfig(duration_s=24.0, width=320, height=240, scenes=6))
    return soak(SoakConfig())


def plot_soak(record: dict[str, Any], folder: Path) -> list[Path]:
    """RSS over time and the latency histogram as PNGs in ``folder`` (the caller claimed
    them)."""
    from vinenav.viz.figure import figure

    samples = np.asarray(record["rss_mb"]["samples"], float)
    rss_png, lat_png = folder / "soak_rss.png", folder / "soak_latency.png"
    with figure(rss_png, 1, 1, figsize=(7, 3.2)) as (_, ax):
        ax.plot(samples[:, 0] / 60.0, samples[:, 2], marker=".")
        ax.set_xlabel("simulated time (min)")
        ax.set_ylabel("RSS (MB)")
        ax.set_title(f"RSS over {record['simulated_s'] / 60:.0f} simulated min")
        ax.grid(alpha=0.3)
    hist = record["latency_histogram"]
    edges = hist["edges_ms"]
    labels = [
        f"{a:g}-{b:g}" if b is not None else f">{a:g}"
        for a, b in zip(edges[:-1], edges[1:], strict=True)
    ]
    with figure(lat_png, 1, 1, figsize=(7, 3.2)) as (_, ax):
        ax.bar(range(len(labels)), hist["counts"])
        ax.set_xticks(range(len(labels)), labels, rotation=45, fontsize=7)
        ax.set_yscale("log")
        ax.set_xlabel("command latency (ms)")
        ax.set_ylabel("commands")
        lat = record["latency_ms"]
        ax.set_title(f"p50 {lat['p50']:.1f} ms, p99 {lat['p99']:.1f} ms, max {lat['max']:.1f} ms")
    return [rss_png, lat_png]
