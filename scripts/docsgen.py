"""Generated documentation: the README's results table, the results pages, the references.

Everything a reader could otherwise find out of date is made here from its source:

* results tables from the measurements under ``docs/results/*.json`` (written by
  ``scripts/measure.py``; a figure without its file reads "not measured yet");
* the CLI reference from the argparse parsers of ``vinenav``;
* the configuration reference from ``vinenav config``;
* the ROS parameter reference from ``src/vinenav/ros/params/vinenav.yaml``;
* the module list from the docstrings under ``src/vinenav``.

Used three ways: as a mkdocs hook (``mkdocs.yml``: ``hooks``), where every
``<!-- generated: NAME -->`` line of a page is replaced by NAME's output; from the command line
(``python scripts/docsgen.py readme`` rewrites the README's table between its markers,
``--check`` only compares, ``python scripts/docsgen.py show NAME`` prints one block); and from
the tests (tests/test_readme.py).
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import io
import json
import os
import re
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
RESULTS_DIR = ROOT / "docs" / "results"
README = ROOT / "README.md"
ROS_PARAMS = ROOT / "src" / "vinenav" / "ros" / "params" / "vinenav.yaml"
NOT_MEASURED = "not measured yet"
PLACEHOLDER = re.compile(r"^<!-- generated: ([a-z0-9-]+) -->$", re.MULTILINE)


class DocsError(Exception):
    """A results file or a generator input that cannot be turned into a page."""


# ---------------------------------------------------------------------------------------------
# Results files


def load_results(directory: Path = RESULTS_DIR) -> dict[str, dict[str, Any]]:
    """Every ``NAME.json`` under ``directory`` by NAME, each checked for the five keys."""
    out: dict[str, dict[str, Any]] = {}
    for path in sorted(directory.glob("*.json")):
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise DocsError(f"{path}: not valid JSON: {exc}") from exc
        missing = [
            k for k in ("command", "machine", "date", "commit", "results") if k not in record
        ]
        if missing:
            raise DocsError(f"{path}: missing key(s) {', '.join(missing)}")
        out[path.stem] = record
    return out


def get(record: dict[str, Any], path: str | tuple[str, ...]) -> Any:
    """``record["results"]`` at a dotted path (or a tuple of keys, for keys with dots in them);
    a missing key names the file and the path."""
    parts = tuple(path.split(".")) if isinstance(path, str) else path
    value: Any = record["results"]
    for part in parts:
        if not isinstance(value, dict) or part not in value:
            where = ".".join(parts)
            raise DocsError(f"{record.get('_name', '?')}.json: results.{where} not found")
        value = value[part]
    return value


def _pct(x: float, digits: int = 0) -> str:
    return f"{100 * x:.{digits}f} %"


def _n(x: float, digits: int = 0) -> str:
    return f"{x:,.{digits}f}"


def machine_text(m: Any) -> str:
    """One line for a ``machine`` entry (a dict from measure.py, or a plain string)."""
    if not isinstance(m, dict):
        return str(m)
    parts = [m.get("cpu") or m.get("arch", "")]
    if m.get("cores"):
        parts.append(f"{m['cores']} cores")
    if m.get("memory_gib"):
        parts.append(f"{m['memory_gib']:.0f} GiB")
    if m.get("gpu"):
        parts.append(f"GPU {m['gpu']}")
    if m.get("os"):
        parts.append(str(m["os"]))
    if m.get("python"):
        parts.append(f"Python {m['python']}")
    load = m.get("load_average_before")
    if load is not None:
        parts.append(f"load average {load:.1f} before the run")
    return ", ".join(p for p in parts if p)


def commit_text(c: Any) -> str:
    if isinstance(c, dict):
        return str(c.get("sha", ""))[:10] + (" (with local changes)" if c.get("dirty") else "")
    return str(c)[:10]


# ---------------------------------------------------------------------------------------------
# The results at a glance (README and results/index.md)


@dataclass(frozen=True)
class Row:
    """One figure of the overview: which file it comes from and how it reads."""

    figure: str
    source: str
    value: Callable[[dict[str, Any]], str]
    goal: str = ""
    met: Callable[[dict[str, Any]], bool] | None = None


def _sim_rows(r: dict[str, Any]) -> str:
    t = get(r, "total")
    return (
        f"{t['rows_completed']}/{t['episodes']} rows, {t['collisions']} collisions, "
        f"lateral RMS {t['lateral_rms_m']:.3f} m"
    )


def _sim_ok(r: dict[str, Any], rms: float | None = None) -> bool:
    t = get(r, "total")
    ok = t["rows_completed"] == t["episodes"] and t["collisions"] == 0
    return ok and (rms is None or t["lateral_rms_m"] <= rms)


def _sun(r: dict[str, Any]) -> str:
    t = get(r, "total")
    return (
        f"{t['rows_completed']}/{t['episodes']} rows, {t['collisions']} collisions, "
        f"CNN drives {_pct(t['source_share']['cnn'])} of frames"
    )


def _obstacle(r: dict[str, Any]) -> str:
    t = get(r, "total")
    closest = t.get("min_obstacle_distance_m")
    near = "" if closest is None else f", closest {closest:.2f} m"
    return (
        f"{t['obstacle_stops']}/{t['obstacle_episodes']} stops, {t['collisions']} collisions{near}"
    )


def _obstacle_ok(r: dict[str, Any]) -> bool:
    t = get(r, "total")
    return bool(t["obstacle_stops"] == t["obstacle_episodes"] > 0 and t["collisions"] == 0)


def _robust(r: dict[str, Any]) -> str:
    a, p = get(r, "accuracy"), get(r, "accuracy_paper_plain")
    return (
        f"{a['in_lane']}/{a['frames']} scenes ({_pct(a['in_lane_fraction'], 1)}); "
        f"the paper's plain detector {_pct(p['in_lane_fraction'], 1)}"
    )


def _speedups(r: dict[str, Any]) -> list[float]:
    return [float(a["speedup_vs_torch"]["onnx_int8"]) for a in get(r, "archs").values()]


def _int8(r: dict[str, Any]) -> str:
    archs = get(r, "archs")
    return ", ".join(f"{a['speedup_vs_torch']['onnx_int8']:.1f}x ({n})" for n, a in archs.items())


def _cnn_acc(r: dict[str, Any]) -> str:
    return f"{get(r, 'report.accuracy'):.4f} on {get(r, 'n')} fresh simulator frames"


def _worst(r: dict[str, Any]) -> str:
    w, m = get(r, "worst_case"), get(r, "memory")
    return (
        f"{_n(w['fps'])} frames/s ({w['median_ms']:.2f} ms median); "
        f"runtime process {m['vmrss_mb']:.0f} MB"
        + (", torch not imported" if not m.get("torch_imported") else "")
    )


def _geometry_text(g: dict[str, Any]) -> str:
    return (
        f"{_pct(g['within_40px'])} within 40 px, {_pct(g['off_80px'], 1)} off > 80 px, "
        f"{_pct(g['false_obstacle_stops'], 1)} false stops, {_pct(g['washout_rejected'])} "
        f"washout rejected, {g['missed_obstacles']}/{g['obstacles_within_stop_distance']} "
        "obstacles missed"
    )


def _geometry_ok(g: dict[str, Any]) -> bool:
    return bool(
        g["within_40px"] >= 0.97
        and g["off_80px"] <= 0.005
        and g["false_obstacle_stops"] <= 0.005
        and g["washout_rejected"] >= 0.99
        and g["missed_obstacles"] == 0
    )


#: soak: the longest a fault may take to a stop (s): the watchdog's timeout + its period
#: (0.5 + 0.1 s, stream faults), planner.max_frozen_s + one frame (0.5 + 0.1 s, frozen), and
#: the faulty frame itself (0 s) for everything else
SOAK_WITHIN_S = {"camera_stop": 0.6, "colour_burst": 0.6, "frozen": 0.6}


def _soak_text(r: dict[str, Any]) -> str:
    faults, rss, lat = get(r, "faults"), get(r, "rss_mb"), get(r, "latency_ms")
    n = sum(f["injected"] for f in faults.values())
    stopped = sum(f["stopped"] for f in faults.values())
    worst = max((f["max_seconds_to_stop"] or 0.0) for f in faults.values())
    return (
        f"{stopped} of {n} faults stopped (slowest {worst:.2f} s); RSS "
        f"{rss['after_warm_up']:.0f} -> {rss['last']:.0f} MB; latency p50 {lat['p50']:.1f} / "
        f"p99 {lat['p99']:.1f} / max {lat['max']:.0f} ms"
    )


def _soak_ok(r: dict[str, Any]) -> bool:
    faults = get(r, "faults")
    in_time = all(
        f["max_seconds_to_stop"] is not None
        and f["max_seconds_to_stop"] <= SOAK_WITHIN_S.get(kind, 0.0) + 1e-9
        for kind, f in faults.items()
        if f["injected"]
    )
    return bool(
        get(r, "all_faults_stopped")
        and in_time
        and get(r, "commands_within_limits.ok")
        and get(r, "rss_mb.growth_after_warm_up") < 10.0
    )


def _worst_ok(r: dict[str, Any]) -> bool:
    return bool(get(r, "worst_case.fps") >= 200 and get(r, "memory.vmrss_mb") < 300)


ROWS: tuple[Row, ...] = (
    Row(
        "Planner.step, depth mode (frame checks, obstacle stop, detector, control law, lane "
        "centring, mount estimate, frozen-camera check), 640x480, one thread",
        "bench-depth",
        lambda r: (
            f"{_n(get(r, 'fps'))} frames/s ({get(r, 'median_ms'):.3f} ms median; "
            f"{_n(get(r, 'without_lane_centring.fps'))} without lane centring)"
        ),
        ">= 2,000 frames/s",
        lambda r: get(r, "fps") >= 2000,
    ),
    Row(
        "detector: window in the lane, random rows (offset, yaw, sky, 10-60 m, holes, noise)",
        "robustness",
        _robust,
    ),
    Row(
        "simulator, dual mode (depth + CNN), 20 episodes",
        "sim-dual",
        _sim_rows,
        "all rows, 0 collisions, RMS <= 0.10 m",
        lambda r: _sim_ok(r, 0.10),
    ),
    Row("simulator, depth layer only, same seeds", "sim-depth", _sim_rows),
    Row(
        "simulator, the paper's control law alone (no lane centring), depth only",
        "sim-paper-law",
        _sim_rows,
    ),
    Row(
        "simulator, dual mode, sunlight washes out depth in 30 % of frames",
        "sim-sunlight30",
        _sun,
        "all rows, 0 collisions",
        _sim_ok,
    ),
    Row(
        "simulator, a person in the lane",
        "sim-person",
        _obstacle,
        "stop every time, 0 collisions",
        _obstacle_ok,
    ),
    Row(
        "simulator, a box in the lane",
        "sim-box",
        _obstacle,
        "stop every time, 0 collisions",
        _obstacle_ok,
    ),
    Row(
        "simulator rendering, 640x480 colour + depth",
        "bench-render",
        lambda r: (
            f"{get(r, 'aligned_640x480_fps'):.1f} frames/s aligned, "
            f"{get(r, 'separate_640x480_fps'):.1f} separate"
        ),
        ">= 8 frames/s",
        lambda r: get(r, "aligned_640x480_fps") >= 8,
    ),
    Row(
        "bundled CNN (INT8, mirror-averaged): accuracy",
        "cnn-bundled",
        _cnn_acc,
        ">= 0.99",
        lambda r: get(r, "report.accuracy") >= 0.99,
    ),
    Row(
        "CNN INT8 vs torch eager fp32, 224x224, one thread",
        "bench-cnn",
        _int8,
        ">= 4x",
        lambda r: min(_speedups(r)) >= 4.0,
    ),
    Row(
        "planner worst case (depth fails, CNN decides), one thread",
        "bench-pipeline",
        _worst,
        ">= 200 frames/s, < 300 MB",
        _worst_ok,
    ),
    Row("the first command: `vinenav sim --episodes 3`", "sim-quick", _sim_rows),
    Row(
        "independent geometry benchmark (ray-cast corridors, depth intrinsics), defaults",
        "geometry",
        lambda r: _geometry_text(get(r, "defaults")),
        ">= 97 % within 40 px, <= 0.5 % off > 80 px and false stops, >= 99 % washout "
        "rejected, all obstacles stopped",
        lambda r: _geometry_ok(get(r, "defaults")),
    ),
    Row(
        "soak: one simulated hour at 10 Hz (the nodes' session, 640x480, INT8 CNN), a fault "
        "every 30 s",
        "soak",
        _soak_text,
        "every fault stopped within the watchdog period (frozen: max_frozen_s + 1 frame; "
        "message faults: on their frame), < 10 MB RSS growth, commands within limits",
        _soak_ok,
    ),
)


def overview_table(results: dict[str, dict[str, Any]], link_prefix: str) -> str:
    """The results-at-a-glance table; ``link_prefix`` leads from the page to docs/results/."""
    lines = ["| figure | measured | goal | met | from |", "|---|---|---|---|---|"]
    for row in ROWS:
        record = results.get(row.source)
        if record is None:
            value, met, src = NOT_MEASURED, "", ""
        else:
            record = {**record, "_name": row.source}
            value = row.value(record)
            met = "" if row.met is None else ("yes" if row.met(record) else "**no**")
            src = f"[{record['date'][:10]}]({link_prefix}{row.source}.json)"
        lines.append(f"| {row.figure} | {value} | {row.goal} | {met} | {src} |")
    return "\n".join(lines)


def readme_table(results: dict[str, dict[str, Any]] | None = None) -> str:
    return overview_table(load_results() if results is None else results, "docs/results/")


MARK_START = "<!-- results-table: start (generated by scripts/docsgen.py; do not edit) -->"
MARK_END = "<!-- results-table: end -->"


def with_table(text: str, table: str) -> str:
    """``text`` with the block between the README's markers replaced by ``table``."""
    start, end = text.find(MARK_START), text.find(MARK_END)
    if start < 0 or end < start:
        raise DocsError(f"README.md: the markers {MARK_START!r} ... {MARK_END!r} are missing")
    return text[: start + len(MARK_START)] + "\n" + table + "\n" + text[end:]


# ---------------------------------------------------------------------------------------------
# Results pages


def provenance(name: str, record: dict[str, Any]) -> str:
    """Where one file's figures came from, as a short list."""
    return "\n".join(
        [
            f"- [`{name}.json`]({name}.json): `{record['command']}`",
            f"    - {record['date']}, commit {commit_text(record['commit'])}",
            f"    - {machine_text(record['machine'])}",
        ]
    )


def _missing(names: list[str]) -> str:
    cmd = " ".join(names)
    return f"*{NOT_MEASURED}*: `bash scripts/measure.sh {cmd}` writes it."


SIM_RUNS = (
    ("sim-quick", "the first command, 3 episodes"),
    ("sim-dual", "dual mode"),
    ("sim-depth", "depth only"),
    ("sim-paper-law", "depth only, paper's law (lane term off)"),
    ("sim-sunlight30", "dual, sunlight on 30 % of frames"),
    ("sim-dual-bursts", "dual, all presets (4 each), 10 s sunlight bursts, share 0.5, 320 x 240"),
    ("sim-cnn", "CNN only, full_canopy"),
    ("sim-cnn-all", "CNN only, all presets (4 each), 320 x 240"),
    ("sim-cnn-each", "CNN only, all presets (20 each), 320 x 240"),
    ("sim-person", "dual, a person in the lane"),
    ("sim-box", "dual, a box in the lane"),
)


def _opt_m(v: float | None) -> str:
    """A figure older results JSON lacks (or a run without such frames): '-'."""
    return "-" if v is None else f"{v:.3f}"


def results_sim(results: dict[str, dict[str, Any]]) -> str:
    head = (
        "| run | episodes | rows completed | collisions | lateral RMS (m) | after 5 m | "
        "lateral max (m) | max after 5 m / on CNN frames (m) | heading RMS (deg) | "
        "frames depth/cnn/obstacle/stop | obstacle stops | closest approach (m) | planner Hz |"
    )
    lines = [head, "|---" * 13 + "|"]
    have, missing = [], []
    for name, label in SIM_RUNS:
        r = results.get(name)
        if r is None:
            missing.append(name)
            lines.append(f"| {label} | {NOT_MEASURED} |" + " |" * 11)
            continue
        have.append(name)
        t = get({**r, "_name": name}, "total")
        s = t["source_share"]
        shares = "/".join(_pct(s[k]) for k in ("depth", "cnn", "obstacle", "stop"))
        settled = t.get("lateral_rms_settled_m")
        obst = f"{t['obstacle_stops']}/{t['obstacle_episodes']}" if t["obstacle_episodes"] else "-"
        closest = t.get("min_obstacle_distance_m")
        lines.append(
            f"| [{label}]({name}.json) | {t['episodes']} | {t['rows_completed']}/{t['episodes']} | "
            f"{t['collisions']} | {t['lateral_rms_m']:.3f} | "
            f"{'-' if settled is None else f'{settled:.3f}'} | {t['lateral_max_m']:.3f} | "
            f"{_opt_m(t.get('lateral_max_settled_m'))} / {_opt_m(t.get('lateral_max_cnn_m'))} | "
            f"{t['heading_rms_deg']:.1f} | {shares} | {obst} | "
            f"{'-' if closest is None else f'{closest:.2f}'} | {t['planner_rate_hz']:.0f} |"
        )
    out = ["\n".join(lines), ""]
    if missing:
        out += [_missing(missing), ""]
    out += [provenance(n, results[n]) for n in have]
    return "\n".join(out)


BLOCK_PRESETS = ("full_canopy", "young_leaves", "dormant", "tall_trellis_red_soil", "sparse_gravel")
BLOCK_RUNS = (
    ("sim-block-all", "all presets in turn, 2 each"),
    ("sim-block-sunlight30-all", "all presets in turn, 2 each, sunlight on 30 % of frames"),
    *((f"sim-block-{p}", p) for p in BLOCK_PRESETS),
    *((f"sim-block-sunlight30-{p}", f"{p}, sunlight on 30 % of frames") for p in BLOCK_PRESETS),
)


def results_block(results: dict[str, dict[str, Any]]) -> str:
    """Whole-block runs (``vinenav sim --block``): rows in order, turns, per-row lateral."""
    head = (
        "| run | episodes | rows in order | turns | collisions | reasoned stops | "
        "turn median (s) | turn max (s) | row lateral RMS median / max (m) | rows <= 0.10 m |"
    )
    lines = [head, "|---" * 10 + "|"]
    have, missing = [], []
    for name, label in BLOCK_RUNS:
        r = results.get(name)
        if r is None:
            missing.append(name)
            lines.append(f"| {label} | {NOT_MEASURED} |" + " |" * 8)
            continue
        have.append(name)
        t = get({**r, "_name": name}, "total")
        med, top = t["turn_time_median_s"], t["turn_time_max_s"]
        lat, lat_max = t["row_lateral_rms_median_m"], t["row_lateral_rms_max_m"]
        lines.append(
            f"| [{label}]({name}.json) | {t['episodes']} | "
            f"{t['rows_in_order']}/{t['rows_expected']} | "
            f"{t['turns_succeeded']}/{t['turns_needed']} | {t['collisions']} | "
            f"{t['reasoned_stops']} | {'-' if med is None else f'{med:.1f}'} | "
            f"{'-' if top is None else f'{top:.1f}'} | "
            + ("-" if lat is None else f"{lat:.3f} / {lat_max:.3f}")
            + f" | {t['rows_within_0_10_m']}/{t['rows_measured']} |"
        )
    out = ["\n".join(lines), ""]
    for name in have:
        why = [w for w in results[name]["results"]["total"]["stop_reasons"]]
        if why:
            out.append(f"- `{name}` stopped: " + "; ".join(f"*{w}*" for w in why))
    if missing:
        out += ["", _missing(missing), ""]
    out += [provenance(n, results[n]) for n in have]
    return "\n".join(out)


def _row_end_cells(r: dict[str, Any]) -> str:
    """One row's row-end cells: events, the error at the event, where it fired, per frame."""
    err, at = r["event_error_m"], r["event_truth_m"]
    rms = r["frame_error_rms_m"]
    return (
        f"{r['one_event']}/{r['episodes']} | {r['missed']} | {r['several_events']} | "
        f"{r['not_reached']} | "
        + ("- | - | " if err is None else f"{err['median']:+.2f} | {err['p90_abs']:.2f} | ")
        + ("- | " if at is None else f"{at['median']:.2f} ({at['min']:.2f}-{at['max']:.2f}) | ")
        + ("-" if rms is None else f"{rms:.2f}")
        + f" | {r['false_frames']} |"
    )


def results_row_end(results: dict[str, dict[str, Any]]) -> str:
    """The row-end detection table (sim-row-end.json): every preset and all together."""
    name = "sim-row-end"
    r = results.get(name)
    if r is None:
        return _missing([name])
    r = {**r, "_name": name}
    total = get(r, "total")
    lines = [
        "| vineyard | one event | missed | several | end not reached | error at the event, "
        "median (m) | p90 abs (m) | fired before the end (m) | per-frame RMS (m) | "
        "false frames |",
        "|---" * 10 + "|",
    ]
    for preset, figures in (total.get("by_vineyard") or {}).items():
        lines.append(f"| {preset} | " + _row_end_cells(figures["row_end"]))
    lines.append("| **all** | " + _row_end_cells(get(r, ("total", "row_end"))))
    return "\n".join(lines) + "\n\n" + provenance(name, r)


def results_detector(results: dict[str, dict[str, Any]]) -> str:
    r = results.get("robustness")
    if r is None:
        return _missing(["robustness"])
    r = {**r, "_name": "robustness"}
    rows = [
        ("this detector", "accuracy", "accuracy_trunks_0.2m"),
        ("the paper's plain version", "accuracy_paper_plain", "accuracy_trunks_0.2m_paper_plain"),
    ]
    lines = [
        "| detector | random rows | sky far | sky invalid | bare trunks up to 0.2 m | "
        "misses: median / max px outside |",
        "|---|---|---|---|---|---|",
    ]
    for label, key, trunks in rows:
        a, t = get(r, (key,)), get(r, (trunks,))
        lines.append(
            f"| {label} | **{_pct(a['in_lane_fraction'], 1)}** ({a['in_lane']}/{a['frames']}) | "
            f"{_pct(a['in_lane_fraction_sky_far'], 1)} | "
            f"{_pct(a['in_lane_fraction_sky_invalid'], 1)} | "
            f"{_pct(t['in_lane_fraction'], 1)} ({t['in_lane']}/{t['frames']}) | "
            f"{a['outside_median_px']:.0f} / {a['outside_max_px']:.0f} |"
        )
    return "\n".join(lines) + "\n\n" + provenance("robustness", r)


GEOMETRY_VARIANTS = (
    ("defaults", "defaults (as `vinenav window`, depth intrinsics)"),
    ("paper_plain", "the paper's plain detector and law"),
    ("true_mount", "defaults told the true camera mount"),
)


def results_geometry(results: dict[str, dict[str, Any]]) -> str:
    r = results.get("geometry")
    if r is None:
        return _missing(["geometry"])
    r = {**r, "_name": "geometry"}
    lines = [
        "| planner | within 40 px | off > 80 px | false obstacle stops | washout rejected | "
        "obstacles missed |",
        "|---|---|---|---|---|---|",
    ]
    for key, label in GEOMETRY_VARIANTS:
        g = get(r, (key,))
        lines.append(
            f"| {label} | **{_pct(g['within_40px'])}** | {_pct(g['off_80px'], 1)} | "
            f"{_pct(g['false_obstacle_stops'], 1)} | {_pct(g['washout_rejected'])} | "
            f"{g['missed_obstacles']} of {g['obstacles_within_stop_distance']} |"
        )
    g = get(r, ("defaults",))
    lines += [
        "",
        f"{get(r, ('scenes',))} scenes: {g['normal_frames']} judged for the row end, "
        f"{g['washed_frames']} washed out, {g['obstacle_frames']} with an obstacle "
        f"({g['obstacles_out_of_view']} of them out of the camera's view). Worst categories "
        "(defaults):",
        "",
        *[f"- {c}" for c in g["worst_categories"]],
    ]
    return "\n".join(lines) + "\n\n" + provenance("geometry", r)


def _ms(t: dict[str, Any]) -> str:
    return f"{t['median_ms']:.3f} ms / {t['p99_ms']:.3f} ms"


#: The depth bench's stages as the docs name them.
STAGE_NAMES = (
    ("frames", "frame checks"),
    ("mount", "mount estimate"),
    ("obstacle", "obstacle"),
    ("detector", "detector"),
    ("law_lane", "law + lane"),
    ("row_end", "row end"),
    ("shaping_telemetry", "shaping + telemetry"),
    ("glue", "all but detector, obstacle, row end"),
)


def _stages_text(stages: dict[str, Any]) -> str:
    """The depth path's per-stage medians, each with its budget where it has one."""
    median, budget = stages["median_ms"], stages.get("budget_ms", {})
    parts = []
    for key, name in STAGE_NAMES:
        text = f"{name} {median[key]:.3f}"
        if key in budget:
            text += f" ({'<=' if median[key] <= budget[key] else 'over'} {budget[key]:g})"
        parts.append(text)
    return "; ".join(parts)


def results_bench(results: dict[str, dict[str, Any]]) -> str:
    out: list[str] = []
    names = ("bench-depth", "bench-render", "bench-cnn", "bench-pipeline")
    missing = [n for n in names if n not in results]
    lines = ["| section | figure | value |", "|---|---|---|"]
    if "bench-depth" in results:
        r = {**results["bench-depth"], "_name": "bench-depth"}
        res, plain = r["results"], get(r, "without_lane_centring")
        lines += [
            f"| depth | Planner.step, depth mode, with lane centring: median / p99 | {_ms(res)} = "
            f"**{_n(res['fps'])} frames/s** |",
            f"| depth | the paper's path (no lane centring) | {_ms(plain)} = "
            f"{_n(plain['fps'])} frames/s |",
            "| depth | yardstick: bare OpenCV threshold + findContours | "
            f"{_ms(get(r, 'opencv_threshold_contours'))} |",
        ]
        if "stages" in res:  # results from before the stage breakdown have none
            stages = _stages_text(res["stages"])
            lines.append(f"| depth | per stage, median ms (budget) | {stages} |")
    if "bench-render" in results:
        r = {**results["bench-render"], "_name": "bench-render"}
        lines += [
            "| render | 640x480 colour + depth: aligned / separate / aligned with shadows | "
            f"{get(r, 'aligned_640x480_fps'):.1f} / {get(r, 'separate_640x480_fps'):.1f} / "
            f"{get(r, 'aligned_shadows_640x480_fps'):.1f} frames/s ({get(r, 'geoms')} geoms) |",
            f"| render | colour 224x224 (CNN data) | {get(r, 'color_224x224_fps'):.1f} frames/s |",
            "| render | environment step (render + sensor + robot) | "
            f"{get(r, 'env_step_fps'):.1f} steps/s |",
        ]
    if "bench-pipeline" in results:
        r = {**results["bench-pipeline"], "_name": "bench-pipeline"}
        w, m, model = get(r, "worst_case"), get(r, "memory"), get(r, "model")
        lines += [
            f"| pipeline | planner worst case ({model['file']}, {model['precision']}, "
            f"{model['input']}): median / p99 | {_ms(w)} = **{_n(w['fps'])} frames/s** |",
            f"| pipeline | the CNN's share (predict on 640x480) | "
            f"{get(r, 'cnn_predict_640x480.median_ms'):.2f} ms |",
            f"| pipeline | resident memory of a runtime process ({m['frames']} frames) | "
            f"{m['vmrss_mb']:.0f} MB (peak {m['peak_rss_mb']:.0f} MB), "
            f"torch imported: {m['torch_imported']} |",
        ]
    if len(lines) > 2:
        out.append("\n".join(lines))
    if "bench-cnn" in results:
        r = {**results["bench-cnn"], "_name": "bench-cnn"}
        variants = ("torch_eager_fp32", "onnx_fp32", "onnx_fp16", "onnx_int8")
        extra = [k for k in next(iter(get(r, "archs").values()))["speedup_vs_torch"]]
        variants += tuple(k for k in extra if k not in variants)
        rows = [
            f"CNN, {get(r, 'input')}, batch {get(r, 'batch')}, {get(r, 'weights')}:",
            "",
            "| arch | variant | median ms | p99 ms | speed-up vs torch | file MB |",
            "|---|---|---:|---:|---:|---:|",
        ]
        for arch, a in get(r, "archs").items():
            for v in variants:
                t = a[v]
                size = f"{t['size_mb']:.1f}" if "size_mb" in t else ""
                rows.append(
                    f"| {arch} | {v} | {t['median_ms']:.2f} | {t['p99_ms']:.2f} | "
                    f"{a['speedup_vs_torch'][v]:.1f}x | {size} |"
                )
        pre = get(r, "runtime_preprocess_640x480.median_ms")
        out.append("\n".join(rows) + f"\n\nPreprocessing 640x480 -> input size: {pre:.2f} ms.")
    if missing:
        out.append(_missing(missing))
    out.append("\n".join(provenance(n, results[n]) for n in names if n in results))
    return "\n\n".join(o for o in out if o)


def results_soak(results: dict[str, dict[str, Any]]) -> str:
    r = results.get("soak")
    if r is None:
        return _missing(["soak"])
    r = {**r, "_name": "soak"}
    lines = [
        "| fault | injected | stopped | frames to a stop (max) | seconds to a stop (max) | "
        "drove before the stop (max) | drove again |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for kind, f in get(r, "faults").items():
        secs = "-" if f["max_seconds_to_stop"] is None else f"{f['max_seconds_to_stop']:.3f}"
        lines.append(
            f"| {kind} | {f['injected']} | {f['stopped']} | {f['max_frames_to_stop']} | "
            f"{secs} | {f['drove_before_stop_max']} | {f['drove_again']} |"
        )
    lat, rss, lim = get(r, "latency_ms"), get(r, "rss_mb"), get(r, "commands_within_limits")
    lines += [
        "",
        "| figure | value |",
        "|---|---|",
        f"| simulated / wall time | {get(r, 'simulated_s'):.0f} s / {get(r, 'wall_s'):.0f} s "
        f"({get(r, 'realtime_factor'):.1f}x real time) |",
        f"| frames, commands, stops | {get(r, 'frames')}, {get(r, 'commands')}, "
        f"{get(r, 'stops')} |",
        f"| command latency (both callbacks, wall): p50 / p95 / p99 / max | {lat['p50']:.2f} / "
        f"{lat['p95']:.2f} / {lat['p99']:.2f} / {lat['max']:.1f} ms ({lat['n']} commands) |",
        f"| RSS: first / after warm-up (10 %) / last / max | {rss['first']:.1f} / "
        f"{rss['after_warm_up']:.1f} / {rss['last']:.1f} / {rss['max']:.1f} MB "
        f"({len(rss['samples'])} samples) |",
        f"| commands: linear min..max, max abs angular, non-finite | "
        f"{lim['min_linear_m_s']:.3f}..{lim['max_linear_m_s']:.3f} m/s (limit "
        f"{lim['limit_linear_m_s']:g}), {lim['max_abs_angular_rad_s']:.3f} rad/s (limit "
        f"{lim['limit_angular_rad_s']:g}), {lim['nonfinite']} |",
        f"| machine load (1 min) at start / end | {get(r, 'load_average_1min.start')} / "
        f"{get(r, 'load_average_1min.end')} |",
    ]
    return "\n".join(lines) + "\n\n" + provenance("soak", r)


def results_cnn(results: dict[str, dict[str, Any]], name: str = "cnn-bundled") -> str:
    r = results.get(name)
    if r is None:
        return _missing([name])
    r = {**r, "_name": name}
    rep = get(r, "report")
    lines = [
        f"`{get(r, 'predictor')}` on {get(r, 'n')} frames:",
        "",
        "| | precision | recall | f1-score | support |",
        "|---|---:|---:|---:|---:|",
    ]
    for key, row in rep.items():
        if isinstance(row, dict):
            lines.append(
                f"| {key} | {row['precision']:.4f} | {row['recall']:.4f} | "
                f"{row['f1']:.4f} | {row['support']} |"
            )
    lines.append(f"| accuracy | | | **{rep['accuracy']:.4f}** | {get(r, 'n')} |")
    dom = get(r, "per_domain")
    if dom:
        lines += ["", "| vineyard type | accuracy | frames |", "|---|---:|---:|"]
        lines += [f"| {d} | {v['accuracy']:.4f} | {v['n']} |" for d, v in dom.items()]
    cm = get(r, "confusion")
    labels = get(r, "labels")
    lines += ["", "Confusion (rows: truth, columns: prediction):", ""]
    lines += ["| | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    lines += [
        f"| {labels[i]} | " + " | ".join(str(v) for v in row) + " |" for i, row in enumerate(cm)
    ]
    return "\n".join(lines) + "\n\n" + provenance(name, r)


def results_cue(results: dict[str, dict[str, Any]]) -> str:
    """The geometric cue, the network and both fused on the proxy family (cue-proxy)."""
    r = results.get("cue-proxy")
    if r is None:
        return _missing(["cue-proxy"])
    r = {**r, "_name": "cue-proxy"}
    lines = [
        f"{get(r, 'n')} frames ({get(r, 'pairs')} mirrored pairs, seed {get(r, 'seed')}), "
        f"class boundary {get(r, 'boundary_deg')} deg:",
        "",
        "| | accuracy | recall left | recall center | recall right | bearing error median |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for key, title in (("network", "network alone"), ("cue", "cue alone"), ("fused", "fused")):
        v = get(r, key)
        rec = v["recall"]
        bearing = v.get("bearing_error_median_deg")
        b = f"{bearing:.2f} deg" if bearing is not None else "-"
        lines.append(
            f"| {title} | **{v['accuracy']:.3f}** | {rec['left']:.3f} | {rec['center']:.3f} | "
            f"{rec['right']:.3f} | {b} |"
        )
    lines += [
        "",
        f"The cue found no row in {get(r, 'cue')['no_answer']} frames (counted as centre). "
        f"Its time per frame on one thread: {get(r, 'cue_ms_640x480'):.2f} ms at 640x480, "
        f"{get(r, 'cue_ms_320x240'):.2f} ms at 320x240 (wall-clock medians; thread CPU "
        f"{get(r, 'cue_cpu_ms_640x480'):.2f} and {get(r, 'cue_cpu_ms_320x240'):.2f} ms).",
    ]
    return "\n".join(lines) + "\n\n" + provenance("cue-proxy", r)


FREEZE_NAMES = {"-1": "whole trunk", "0": "nothing"}


def _freeze_name(depth: str) -> str:
    """``--freeze-blocks N`` in words: N >= 1 freezes the stem and blocks 0..N-1."""
    return FREEZE_NAMES.get(depth, f"stem + blocks 0-{int(depth) - 1}")


def results_cnn_freeze(results: dict[str, dict[str, Any]]) -> str:
    """One run per freeze depth, each judged on held-out families (cnn-freeze)."""
    r = results.get("cnn-freeze")
    if r is None:
        return _missing(["cnn-freeze"])
    r = {**r, "_name": "cnn-freeze"}
    families = get(r, "held_out_families")
    lines = [
        "| frozen (`--freeze-blocks`) | trainable parameters | val accuracy (training domain) | "
        + " | ".join(f"held out: {f} (recall l/c/r)" for f in families)
        + " | held-out mean | train time |",
        "|---|---:|---:|" + "---:|" * len(families) + "---:|---:|",
    ]
    for depth, row in get(r, "depths").items():
        cells = []
        for f in families:
            v = row["held_out"][f]
            rec = "/".join(f"{v['recall'][k]:.2f}" for k in ("left", "center", "right"))
            cells.append(f"{v['accuracy']:.3f} ({rec})")
        mean = f"{row['held_out_mean_accuracy']:.3f}"
        if int(depth) == get(r, "choice"):
            mean = f"**{mean}**"
        lines.append(
            f"| {_freeze_name(depth)} (`{depth}`) | {row['trainable_parameters']:,} | "
            f"{row['val_accuracy']:.3f} (epoch {row['best_epoch']} of {row['epochs']}) | "
            + " | ".join(cells)
            + f" | {mean} | {row['train_seconds'] / 60:.1f} min |"
        )
    choice, by_val = get(r, "choice"), get(r, "choice_by_val")
    lines += [
        "",
        f"Chosen on the held-out families: `--freeze-blocks {choice}` "
        f"({_freeze_name(str(choice))}); the validation split would have chosen "
        f"`{by_val}` ({'the same' if choice == by_val else 'a different one'}).",
    ]
    return "\n".join(lines) + "\n\n" + provenance("cnn-freeze", r)


def results_cnn_field(results: dict[str, dict[str, Any]]) -> str:
    """Accuracy on a vineyard type before and after fine-tuning on the robot's own labels."""
    r = results.get("cnn-field")
    if r is None:
        return _missing(["cnn-field"])
    r = {**r, "_name": "cnn-field"}

    def rec(key: str) -> str:
        v = get(r, key)
        return "/".join(f"{v[k]:.2f}" for k in ("left", "center", "right"))

    new = get(r, "new_vineyard")
    lines = [
        f"| model | accuracy on {get(r, 'test_frames')} {new} frames (recall l/c/r) | "
        "accuracy on the training domain's test split |",
        "|---|---:|---:|",
        f"| before (never saw {new}) | {get(r, 'accuracy_before'):.3f} ({rec('recall_before')}) | "
        f"{_opt_m(r['results'].get('old_accuracy_before'))} |",
        f"| fine-tuned on the robot's labels | **{get(r, 'accuracy_after'):.3f}** "
        f"({rec('recall_after')}) | {_opt_m(r['results'].get('old_accuracy_after'))} |",
    ]
    if "accuracy_oracle" in r["results"]:
        lines.append(
            f"| control: the same frames, true labels | {get(r, 'accuracy_oracle'):.3f} "
            f"({rec('recall_oracle')}) | - |"
        )
    wrong = get(r, "wrong_auto_label_share")
    counts = get(r, "auto_labels_by_class")
    lines += [
        "",
        f"The robot labelled {get(r, 'auto_labels')} frames "
        f"(left/center/right {counts['left']}/{counts['center']}/{counts['right']}); "
        + ("" if wrong is None else f"{100 * wrong:.1f} % disagree with the simulator's truth ")
        + f"(class boundary {get(r, 'truth_boundary_deg')} deg).",
    ]
    return "\n".join(lines) + "\n\n" + provenance("cnn-field", r)


def results_files(results: dict[str, dict[str, Any]]) -> str:
    if not results:
        return f"*No results files yet.* {_missing([])}"
    lines = ["| file | command | date | commit |", "|---|---|---|---|"]
    for name, r in results.items():
        lines.append(
            f"| [`{name}.json`]({name}.json) | `{r['command']}` | {r['date']} | "
            f"{commit_text(r['commit'])} |"
        )
    return "\n".join(lines)


def measurements_list() -> str:
    """Every measurement scripts/measure.py knows, with its command (even unmeasured ones)."""
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import measure
    finally:
        sys.path.pop(0)
    lines = ["| name | cheap | command |", "|---|---|---|"]
    for m in measure.MEASUREMENTS:
        lines.append(f"| `{m.name}` | {'yes' if m.cheap else ''} | `{m.command_text()}` |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# References


@contextlib.contextmanager
def _this_checkout() -> Iterator[None]:
    """Import vinenav from this checkout's src/, whatever the environment has installed."""
    src = str(ROOT / "src")
    sys.path.insert(0, src)
    old_columns = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "102"  # argparse wraps help at COLUMNS - 2
    try:
        yield
    finally:
        sys.path.remove(src)
        if old_columns is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old_columns


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:  # argparse has no public way to list subparsers
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def cli_reference() -> str:
    """``vinenav --help`` and every (sub)command's help, from the parsers themselves."""
    with _this_checkout():
        from vinenav.cli.main import build_parser

        parser = build_parser()
        out = ["## `vinenav`", "", "```text", parser.format_help().rstrip(), "```"]

        def walk(p: argparse.ArgumentParser, depth: int) -> None:
            for sub in _subcommands(p).values():
                if not sub.add_help:
                    continue  # a placeholder for a command left out of this build
                out.extend(
                    ["", f"{'#' * depth} `{sub.prog}`", "", "```text", sub.format_help().rstrip()]
                )
                out.append("```")
                walk(sub, depth + 1)

        walk(parser, 2)
    return "\n".join(out)


def config_yaml() -> str:
    """What ``vinenav config`` prints: every key, its default and its comment."""
    with _this_checkout():
        from vinenav.cli.main import main

        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            code = main(["config"])
    if code != 0:
        raise DocsError(f"'vinenav config' exited with {code}")
    return buf.getvalue()


_YAML_LINE = re.compile(
    # (``/**``: the ROS parameter file's key, every node in any namespace)
    r"^(?P<indent> *)(?P<key>[A-Za-z0-9_]+|/\*\*):(?P<value>[^#]*?)(?: +# ?(?P<doc>.*))?$"
)


def yaml_keys(text: str, skip: int = 0) -> list[tuple[str, str, str, bool]]:
    """(dotted key, value, comment, is_section) of a commented YAML file, in file order.

    The files are the project's own (``vinenav config``, the ROS parameter file): two-space
    indentation, one key per line, a ``# comment`` after it. ``skip`` drops that many outer
    levels (the ROS file's ``/**: ros__parameters:``).
    """
    stack: list[str] = []
    rows = []
    for n, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        m = _YAML_LINE.match(line)
        if m is None:
            raise DocsError(f"line {n} is not 'key: value  # comment': {line!r}")
        level = len(m["indent"]) // 2
        del stack[level:]
        stack.append(m["key"])
        value = m["value"].strip()
        if level >= skip:
            rows.append((".".join(stack[skip:]), value, (m["doc"] or "").strip(), value == ""))
    return rows


def _key_tables(rows: list[tuple[str, str, str, bool]]) -> str:
    out: list[str] = []
    for key, value, doc, is_section in rows:
        if "." not in key:  # a top-level section: its own table
            out += ["", f"## `{key}`", ""]
            if doc:
                out += [doc, ""]
            out += ["| key | default | meaning |", "|---|---|---|"]
        elif is_section:
            out.append(f"| **`{key}`** | | {_cell(doc)} |")
        else:
            out.append(f"| `{key}` | `{_cell(value)}` | {_cell(doc)} |")
    return "\n".join(out).strip()


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def config_reference() -> str:
    text = config_yaml()
    return (
        _key_tables(yaml_keys(text))
        + "\n\n## As a file\n\nThe same output, which is itself a valid configuration file:\n\n"
        + "```yaml\n"
        + text.rstrip()
        + "\n```"
    )


def ros_params_reference() -> str:
    rows = yaml_keys(ROS_PARAMS.read_text(encoding="utf-8"), skip=2)
    return _key_tables(rows).replace("## `", "### `")


def modules_reference() -> str:
    """Every module under src/vinenav with the first sentence of its docstring (no import)."""
    base = ROOT / "src" / "vinenav"
    lines = ["| module | what it holds |", "|---|---|"]
    for path in sorted(base.rglob("*.py")):
        rel = path.relative_to(base.parent).with_suffix("")
        name = ".".join(rel.parts)
        if path.name == "__init__.py":
            name = name.removesuffix(".__init__")
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
        first = " ".join(doc.split("\n\n")[0].split())
        if path.name == "__init__.py" and not first:
            continue
        lines.append(f"| `{name}` | {_cell(first)} |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# The mkdocs hook and the command line

GENERATORS: dict[str, Callable[[], str]] = {
    "results-overview": lambda: overview_table(load_results(), ""),
    "results-files": lambda: results_files(load_results()),
    "results-sim": lambda: results_sim(load_results()),
    "results-block": lambda: results_block(load_results()),
    "results-detector": lambda: results_detector(load_results()),
    "results-row-end": lambda: results_row_end(load_results()),
    "results-geometry": lambda: results_geometry(load_results()),
    "results-bench": lambda: results_bench(load_results()),
    "results-cnn": lambda: results_cnn(load_results()),
    "results-soak": lambda: results_soak(load_results()),
    "results-cnn-proxy": lambda: results_cnn(load_results(), "cnn-proxy"),
    "results-cue": lambda: results_cue(load_results()),
    "results-cnn-freeze": lambda: results_cnn_freeze(load_results()),
    "results-cnn-field": lambda: results_cnn_field(load_results()),
    "measurements": measurements_list,
    "cli": cli_reference,
    "config": config_reference,
    "ros-params": ros_params_reference,
    "modules": modules_reference,
}


def expand(markdown: str, where: str = "page") -> str:
    """``markdown`` with every ``<!-- generated: NAME -->`` line replaced by NAME's output."""

    def one(m: re.Match[str]) -> str:
        name = m.group(1)
        if name not in GENERATORS:
            raise DocsError(
                f"{where}: unknown generated block {name!r} (known: {', '.join(GENERATORS)})"
            )
        return GENERATORS[name]()

    return PLACEHOLDER.sub(one, markdown)


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:  # mkdocs hook
    return expand(markdown, page.file.src_uri)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    r = sub.add_parser("readme", help="rewrite the README's results table from docs/results/")
    r.add_argument("--check", action="store_true", help="only compare; exit 1 when it differs")
    s = sub.add_parser("show", help="print one generated block")
    s.add_argument("name", choices=sorted(GENERATORS))
    args = parser.parse_args(argv)
    if args.what == "show":
        print(GENERATORS[args.name]())
        return 0
    text = README.read_text(encoding="utf-8")
    new = with_table(text, readme_table())
    if args.check:
        if new != text:
            print(
                "README.md: the results table differs from docs/results/; run "
                "'python scripts/docsgen.py readme'",
                file=sys.stderr,
            )
            return 1
        return 0
    if new != text:
        README.write_text(new, encoding="utf-8")
        print("README.md: results table rewritten")
    return 0


if __name__ == "__main__":
    sys.exit(main())
