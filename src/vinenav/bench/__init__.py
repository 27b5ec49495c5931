"""The benchmarks behind ``vinenav bench``: a registry of sections, each in its own module.

A section is a function ``(quick: bool) -> dict`` (JSON-able; ``quick`` = fewer repeats),
registered under its name with :func:`section`. The entries below import their module only
when run, so listing the sections loads neither torch nor MuJoCo, and a section whose extra
is not installed is skipped by :mod:`vinenav.bench.runner`. Timings come from
:mod:`vinenav.bench.timing`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

SectionFn = Callable[[bool], dict[str, Any]]


@dataclass(frozen=True)
class Section:
    name: str
    summary: str
    run: SectionFn


#: name -> section, in the order ``vinenav bench`` runs them.
SECTIONS: dict[str, Section] = {}


def section(name: str, summary: str) -> Callable[[SectionFn], SectionFn]:
    """Register the decorated function as the section ``name``."""

    def register(fn: SectionFn) -> SectionFn:
        if name in SECTIONS:
            raise ValueError(f"bench section {name!r} is registered twice")
        SECTIONS[name] = Section(name, summary, fn)
        return fn

    return register


@section("depth", "planner depth layer: time per frame; detector accuracy")
def _depth(quick: bool) -> dict[str, Any]:
    from vinenav.bench.depth import bench_depth

    return bench_depth(quick=quick)


@section("render", "simulator frame rates (MuJoCo)")
def _render(quick: bool) -> dict[str, Any]:
    from vinenav.bench.render import bench_render

    return bench_render(quick=quick)


@section("cnn", "CNN latency per variant: torch eager, ONNX fp32/fp16/int8, pruned")
def _cnn(quick: bool) -> dict[str, Any]:
    from vinenav.bench.cnn import bench_cnn

    return bench_cnn(quick=quick)


@section("pipeline", "planner worst case with the INT8 CNN; runtime memory")
def _pipeline(quick: bool) -> dict[str, Any]:
    from vinenav.bench.pipeline import bench_pipeline

    return bench_pipeline(quick=quick)


@section("geometry", "row ends, obstacle stops, washout on independent ray-cast corridors")
def _geometry(quick: bool) -> dict[str, Any]:
    from vinenav.bench.geometry import bench_geometry

    return bench_geometry(quick=quick)


@section("soak", "simulated driving with faults injected: RSS, latency, time to a stop")
def _soak(quick: bool) -> dict[str, Any]:
    from vinenav.bench.soak import bench_soak

    return bench_soak(quick=quick)


@section("cue", "geometric cue, network and both fused on the held-out proxy family; cue speed")
def _cue(quick: bool) -> dict[str, Any]:
    from vinenav.bench.cue import bench_cue

    return bench_cue(quick=quick)
