"""Rerun the measured figures and write them to docs/results/NAME.json.

Each measurement is one ``vinenav`` command (with set-up commands before it where it needs
data); its own JSON output becomes the file's ``results``, and this wrapper adds what makes
a figure traceable: ``command`` (as a person would type it), ``machine``, ``date`` (UTC) and
``commit``. Afterwards the README's results table is regenerated (scripts/docsgen.py).

    bash scripts/measure.sh                 # everything (about an hour on 2 cores)
    bash scripts/measure.sh --cheap         # the quick ones only (about two minutes)
    bash scripts/measure.sh sim-dual robustness
    bash scripts/measure.sh --list

Run the expensive ones (bench-*, the 20-episode simulations) on an otherwise idle machine:
the speeds are only as good as the machine was quiet (its load average is recorded).
"""

from __future__ import annotations

import argparse
import datetime
import importlib.metadata
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
RESULTS_DIR = ROOT / "docs" / "results"
CNN_DATA = "data/measure/cnn-seed1"  # under /data/, which git ignores
PROXY_DATA = "data/measure/proxy-seed1"  # the held-out proxy family: nobody trains on it
CNN_RAND_DATA = "data/measure/cnn-rand-seed2"
CNN_OOD_DATA = "data/measure/cnn-ood-seed3"


def _bench(section: str) -> Callable[[dict[str, Any]], dict[str, Any]]:
    def pick(out: dict[str, Any]) -> dict[str, Any]:
        result: dict[str, Any] = out["sections"][section]
        return result

    return pick


def _robustness(out: dict[str, Any]) -> dict[str, Any]:
    depth = out["sections"]["depth"]
    return {k: v for k, v in depth.items() if k.startswith("accuracy")}


def _without_command(out: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in out.items() if k not in ("command", "machine")}


@dataclass(frozen=True)
class Measurement:
    """One results file: the command (argv after ``vinenav``) that writes JSON to ``--json``."""

    name: str
    argv: tuple[str, ...]
    cheap: bool = False
    setup: tuple[tuple[str, ...], ...] = ()
    pick: Callable[[dict[str, Any]], dict[str, Any]] = field(default=_without_command)
    clean: tuple[str, ...] = ()  # folders removed before the set-up runs

    def command_text(self) -> str:
        steps = [*self.setup, self.argv]
        return " && ".join("vinenav " + shlex.join(s) for s in steps)


SIM = ("sim", "--quiet")
BLOCK = (*SIM, "--block", "6", "--episodes", "20", "--seed", "500", "--headland-m", "5")
BLOCK = (*BLOCK, "--row-length", "20", "--set", "sim.image_scale=0.5")
BLOCK_PRESETS = ("full_canopy", "young_leaves", "dormant", "tall_trellis_red_soil", "sparse_gravel")
# Issue 11: what to unfreeze, chosen on held-out families, and the field-learning gain on a
# vineyard type the start model never saw (dormant). A reduced scale for 2 shared cores: 1,000
# randomised frames of the other four presets (+100 with no row), 4 epochs, 120 x 160 input.
HOLD_DATA = "data/measure/hold-dormant"
HOLD_TRAIN = f"{HOLD_DATA}/train"  # randomised, every preset but dormant
HOLD_RECIPE = ("--arch", "efficientnet_lite0", "--input-size", "120", "160", "--batch-size", "64")
HOLD_RECIPE += ("--zoom", "0.15", "--brightness", "0.3", "--colour", "0.3", "--mirror")
HOLD_RECIPE += ("--mirror-average", "--heading", "--seed", "0", "--threads", "2")
HOLD_RECIPE += ("--trivial-augment", "--erase", "0.25")
HOLD_SETUP: tuple[tuple[str, ...], ...] = (
    ("dataset", "synth", "--out", HOLD_TRAIN, "--n", "1000", "--size", "180", "240", "--seed")
    + ("31", "--style", "randomized", "--frames-per-vineyard", "25", "--ood-share", "0.1")
    + ("--vineyard", "full_canopy", "young_leaves", "tall_trellis_red_soil", "sparse_gravel"),
    ("dataset", "split", HOLD_TRAIN, "--seed", "0"),
)
FREEZE_DEPTHS = ("-1", "4", "2", "0")  # whole trunk, stem + blocks 0-3, stem + 0-1, nothing


def _hold_train(out: str, depth: str, extra: tuple[str, ...] = ()) -> tuple[str, ...]:
    """One run of the held-out recipe; a frozen part is cached once per epoch's copy."""
    cache = ("--cache-copies", "4") if depth in ("-1", "4") else ()
    head = ("train", "--data", HOLD_TRAIN, "--out", out, "--pretrained", "imagenet")
    tail = ("--freeze-blocks", depth, "--epochs", "4", "--lr", "3e-4", *cache, *extra)
    return head + HOLD_RECIPE + tail


def _freeze_setup() -> tuple[tuple[str, ...], ...]:
    proxy, rand = f"{HOLD_DATA}/proxy-seed4", f"{HOLD_DATA}/dormant-rand"
    steps: list[tuple[str, ...]] = [
        *HOLD_SETUP,
        # Held out 1: the proxy family at a seed nobody else uses (seed 1 stays for cnn-proxy).
        ("dataset", "proxy", "--out", proxy, "--n", "150", "--seed", "4"),
        # Held out 2: randomised frames of the preset the training leaves out.
        ("dataset", "synth", "--out", rand, "--n", "300", "--size", "180", "240", "--seed", "32")
        + ("--style", "randomized", "--frames-per-vineyard", "25", "--vineyard", "dormant"),
        ("dataset", "split", rand, "--fractions", "0", "0", "1"),
    ]
    for depth in FREEZE_DEPTHS:
        run = f"{HOLD_DATA}/freeze/freeze_{depth}"
        steps.append(_hold_train(run, depth))
        for family, data in (("proxy", proxy), ("dormant_rand", rand)):
            report = f"{run}/heldout_{family}.json"
            steps.append(("evaluate", run, "--data", data, "--json", report))
    return tuple(steps)


def _field_setup() -> tuple[tuple[str, ...], ...]:
    start, test = f"{HOLD_DATA}/freeze/freeze_4", f"{HOLD_DATA}/dormant-test"
    auto, oracle, run = f"{HOLD_DATA}/dormant-auto", f"{HOLD_DATA}/dormant-oracle", FIELD_RUN
    finetune = ("--finetune", start, "--replay", HOLD_TRAIN, "--replay-share", "0.3") + HOLD_RECIPE
    finetune += ("--freeze-blocks", "4", "--cache-copies", "3", "--epochs", "3", "--lr", "1e-4")
    return (
        *HOLD_SETUP,
        _hold_train(start, "4"),
        # Frames of the unseen type as the simulator renders it, apart from the robot's own.
        ("dataset", "synth", "--out", test, "--n", "300", "--size", "180", "240", "--seed", "33")
        + ("--vineyard", "dormant"),
        ("dataset", "split", test, "--fractions", "0", "0", "1"),
        ("evaluate", start, "--data", test, "--json", f"{run}/before.json"),
        ("evaluate", start, "--data", HOLD_TRAIN, "--json", f"{run}/old_before.json"),
        ("autolabel", "--vineyard", "dormant", "--frames", "300", "--out", auto, "--seed", "3")
        + ("--no-progress",),
        ("train", "--data", auto, "--out", f"{run}/ft", *finetune),
        ("evaluate", f"{run}/ft", "--data", test, "--json", f"{run}/after.json"),
        ("evaluate", f"{run}/ft", "--data", HOLD_TRAIN, "--json", f"{run}/old_after.json"),
        # The control: the same frames with the simulator's true labels and yaw.
        ("experiment", "field", "--oracle", auto, oracle),
        ("train", "--data", oracle, "--out", f"{run}/oracle", *finetune),
        ("evaluate", f"{run}/oracle", "--data", test, "--json", f"{run}/oracle_after.json"),
    )


FIELD_RUN = f"{HOLD_DATA}/field"
MEASUREMENTS: tuple[Measurement, ...] = (
    Measurement("sim-quick", (*SIM, "--episodes", "3"), cheap=True),
    Measurement("sim-dual", (*SIM, "--episodes", "20", "--seed", "100")),
    Measurement("sim-depth", (*SIM, "--episodes", "20", "--seed", "100", "--mode", "depth")),
    Measurement(
        "sim-paper-law",
        (*SIM, "--episodes", "20", "--seed", "100", "--mode", "depth")
        + ("--config", "configs/paper_law.yaml"),
    ),
    # The CNN backup alone (issue 11's target: >= 90 % rows, 0 collisions, RMS <= 0.20 m).
    Measurement("sim-cnn", (*SIM, "--episodes", "20", "--seed", "100", "--mode", "cnn")),
    # Issue 11's targets on every preset (half resolution, 320 x 240). The target is 20
    # episodes per preset (--episodes 100, about 30 min on 2 shared cores each); these entries
    # run 4 per preset (--episodes 20) so that they fit in a session.
    # The same at the target's size: 20 episodes per preset (about 30 min on 2 cores).
    Measurement(
        "sim-cnn-each",
        (*SIM, "--episodes", "100", "--seed", "100", "--mode", "cnn", "--vineyard", "all")
        + ("--set", "sim.image_scale=0.5"),
    ),
    Measurement(
        "sim-cnn-all",
        (*SIM, "--episodes", "20", "--seed", "100", "--mode", "cnn", "--vineyard", "all")
        + ("--set", "sim.image_scale=0.5"),
    ),
    # Dual mode with the depth washed out for 10 s at a stretch: bursts of exactly 100 frames
    # at 10 Hz, share 0.5, the whole frame each time (target: 100 % rows, 0 collisions, max
    # lateral offset <= 0.30 m; the start pose is up to 0.4 m off: read lateral_max_settled_m
    # and lateral_max_cnn_m).
    Measurement(
        "sim-dual-bursts",
        (*SIM, "--episodes", "20", "--seed", "100", "--vineyard", "all", "--sunlight", "0.5")
        + ("--sunlight-burst-frames", "100", "--set", "sim.sensor.sunlight_region_share=0")
        + ("--set", "sim.image_scale=0.5"),
    ),
    Measurement("sim-sunlight30", (*SIM, "--episodes", "20", "--seed", "100", "--sunlight", "0.3")),
    Measurement("sim-person", (*SIM, "--episodes", "20", "--seed", "200", "--obstacle", "person")),
    Measurement("sim-box", (*SIM, "--episodes", "10", "--seed", "300", "--obstacle", "box")),
    # Whole-block driving (issue 15's target): 6 rows of 20 m, headland 5 m, 20 episodes per
    # preset at half resolution (320 x 240), with and without sunlight on 30 % of frames; one
    # episode takes about a minute on one core (some 3.5 hours for all ten).
    *(
        Measurement(f"sim-block-{preset}", (*BLOCK, "--vineyard", preset))
        for preset in BLOCK_PRESETS
    ),
    *(
        Measurement(
            f"sim-block-sunlight30-{preset}",
            (*BLOCK, "--vineyard", preset, "--seed", "600", "--sunlight", "0.3"),
        )
        for preset in BLOCK_PRESETS
    ),
    # The same blocks, 2 episodes per preset in one run each (--vineyard all): what fits in a
    # session beside the rest.
    Measurement(
        "sim-block-all",
        (*SIM, "--block", "6", "--episodes", "10", "--seed", "500", "--headland-m", "5")
        + ("--row-length", "20", "--set", "sim.image_scale=0.5", "--vineyard", "all"),
    ),
    Measurement(
        "sim-block-sunlight30-all",
        (*SIM, "--block", "6", "--episodes", "10", "--seed", "600", "--headland-m", "5")
        + ("--row-length", "20", "--set", "sim.image_scale=0.5", "--vineyard", "all")
        + ("--sunlight", "0.3"),
    ),
    # Row-end detection over every preset in turn (10 each), 12 m rows, the episode ended
    # 1 m before the canopy end (not 3 m) so that a late row-end event is seen too.
    Measurement(
        "sim-row-end",
        (*SIM, "--episodes", "50", "--seed", "400", "--vineyard", "all", "--row-length", "12")
        + ("--set", "sim.row_end_margin_m=1.0"),
    ),
    Measurement("robustness", ("bench", "--only", "depth"), cheap=True, pick=_robustness),
    Measurement("bench-depth", ("bench", "--only", "depth"), pick=_bench("depth")),
    Measurement("bench-render", ("bench", "--only", "render"), pick=_bench("render")),
    Measurement("bench-cnn", ("bench", "--only", "cnn"), pick=_bench("cnn")),
    Measurement("bench-pipeline", ("bench", "--only", "pipeline"), pick=_bench("pipeline")),
    Measurement("geometry", ("bench", "--only", "geometry"), pick=_bench("geometry")),
    # One simulated hour at 10 Hz with faults every 30 s (7 minutes of wall time on 2 cores).
    Measurement("soak", ("bench", "soak", "--duration-s", "3600")),
    Measurement(
        "cnn-bundled",
        ("evaluate", "src/vinenav/assets/models/default.onnx", "--data", CNN_DATA),
        cheap=True,
        setup=(
            # Fresh frames: the bundled model was trained on seed 0's.
            ("dataset", "synth", "--out", CNN_DATA, "--n", "750", "--size", "180", "240")
            + ("--seed", "1"),
            ("dataset", "split", CNN_DATA, "--fractions", "0", "0", "1"),
        ),
        clean=(CNN_DATA,),
    ),
    Measurement(
        "cnn-proxy",
        ("evaluate", "default", "--data", PROXY_DATA),
        setup=(("dataset", "proxy", "--out", PROXY_DATA, "--n", "300", "--seed", "1"),),
        clean=(PROXY_DATA,),
    ),
    Measurement("cue-proxy", ("bench", "--only", "cue"), pick=_bench("cue")),
    Measurement(
        "cnn-randomized",
        ("evaluate", "default", "--data", CNN_RAND_DATA),
        setup=(
            # Randomised frames (continuous yaw, field of view, mount, blur, JPEG): seed 2.
            ("dataset", "synth", "--out", CNN_RAND_DATA, "--n", "450", "--size", "180", "240")
            + ("--seed", "2", "--style", "randomized", "--frames-per-vineyard", "30"),
            ("dataset", "split", CNN_RAND_DATA, "--fractions", "0", "0", "1"),
        ),
        clean=(CNN_RAND_DATA,),
    ),
    Measurement(
        "cnn-ood",
        ("evaluate", "default", "--data", CNN_OOD_DATA),
        setup=(
            # As many frames with no row in view (headland, wall, sky, a person, noise) as
            # randomised row frames: the report's `ood` has the share the robot would drive on.
            ("dataset", "synth", "--out", CNN_OOD_DATA, "--n", "150", "--size", "180", "240")
            + ("--seed", "3", "--style", "randomized", "--frames-per-vineyard", "30")
            + ("--ood-share", "1.0"),
            ("dataset", "split", CNN_OOD_DATA, "--fractions", "0", "0", "1"),
        ),
        clean=(CNN_OOD_DATA,),
    ),
    # Issue 11 item 1: one run per freeze depth, each judged on two families no training or
    # epoch choice sees (the proxy at seed 4, randomised dormant frames); about 1.5 h on 2 cores.
    Measurement(
        "cnn-freeze",
        ("experiment", "freeze", f"{HOLD_DATA}/freeze"),
        setup=_freeze_setup(),
        clean=(HOLD_DATA,),
    ),
    # Issue 11 item 6: the robot labels dormant (never in training) with its depth layer, the
    # start model is fine-tuned on its labels; accuracy on other dormant frames before/after.
    Measurement(
        "cnn-field",
        ("experiment", "field", FIELD_RUN, f"{HOLD_DATA}/dormant-auto"),
        setup=_field_setup(),
        clean=(HOLD_DATA,),
    ),
)


def _read(path: str) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError:
        return ""


def machine() -> dict[str, Any]:
    """What the figures depend on: CPU, cores, memory, OS, Python, the libraries, the load."""
    cpu = next(
        (
            ln.split(":", 1)[1].strip()
            for ln in _read("/proc/cpuinfo").splitlines()
            if ln.startswith("model name")
        ),
        platform.processor() or platform.machine(),
    )
    mem_kib = next(
        (
            int(ln.split()[1])
            for ln in _read("/proc/meminfo").splitlines()
            if ln.startswith("MemTotal:")
        ),
        0,
    )
    gpu = ""
    if shutil.which("nvidia-smi"):
        done = subprocess.run(
            ["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"],
            capture_output=True,
            text=True,
            check=False,
        )
        gpu = done.stdout.strip().replace("\n", ", ") if done.returncode == 0 else ""
    versions = {}
    for dist in ("numpy", "opencv-python-headless", "onnxruntime", "mujoco", "torch"):
        try:
            versions[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            continue
    return {
        "cpu": cpu,
        "arch": platform.machine(),
        "cores": os.cpu_count(),
        "memory_gib": round(mem_kib / 2**20, 1),
        "gpu": gpu or None,
        "os": platform.platform(terse=True),
        "python": platform.python_version(),
        "packages": versions,
        "load_average_before": round(os.getloadavg()[0], 2),
    }


def commit() -> dict[str, Any]:
    """HEAD, and whether tracked files (other than the results and the README) differ."""

    def git(*args: str) -> str:
        done = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=False)
        return done.stdout.strip() if done.returncode == 0 else ""

    changed = git(
        "status",
        "--porcelain",
        "--untracked-files=no",
        "--",
        ".",
        ":(exclude)docs/results",
        ":(exclude)README.md",
    )
    return {"sha": git("rev-parse", "HEAD") or "unknown", "dirty": bool(changed)}


def run_one(m: Measurement, python: str) -> dict[str, Any]:
    """Run ``m`` and return its record (not yet written)."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]),
    }
    env.setdefault("MUJOCO_GL", "egl")
    for folder in m.clean:
        shutil.rmtree(ROOT / folder, ignore_errors=True)
    record: dict[str, Any] = {
        "command": m.command_text(),
        "machine": machine(),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "commit": commit(),
    }
    start = time.perf_counter()
    for step in m.setup:
        subprocess.run([python, "-m", "vinenav", *step], cwd=ROOT, env=env, check=True)
    with tempfile.TemporaryDirectory(prefix="vinenav-measure-") as tmp:
        out = Path(tmp) / "out.json"
        argv = [python, "-m", "vinenav", *m.argv, "--json", str(out)]
        subprocess.run(argv, cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL)
        raw = json.loads(out.read_text(encoding="utf-8"))
    record["results"] = m.pick(raw)
    record["machine"]["wall_s"] = round(time.perf_counter() - start, 1)
    return record


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="measurements to run (default: all)")
    parser.add_argument("--cheap", action="store_true", help="only the quick ones")
    parser.add_argument("--list", action="store_true", help="list the measurements and exit")
    parser.add_argument("--python", default=sys.executable, help="interpreter that runs vinenav")
    args = parser.parse_args(argv)
    known = {m.name: m for m in MEASUREMENTS}
    if args.list:
        for m in MEASUREMENTS:
            print(f"{m.name:16} {'cheap' if m.cheap else '     '}  {m.command_text()}")
        return 0
    unknown = [n for n in args.names if n not in known]
    if unknown:
        parser.error(f"unknown measurement(s) {', '.join(unknown)} (known: {', '.join(known)})")
    chosen = [known[n] for n in args.names] if args.names else list(MEASUREMENTS)
    if args.cheap:
        chosen = [m for m in chosen if m.cheap]
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    failed = []
    for m in chosen:
        print(f"[measure] {m.name}: {m.command_text()}", flush=True)
        try:
            record = run_one(m, args.python)
        except (subprocess.CalledProcessError, OSError, KeyError, ValueError) as exc:
            print(f"[measure] {m.name} FAILED: {exc}", file=sys.stderr)
            failed.append(m.name)
            continue
        path = RESULTS_DIR / f"{m.name}.json"
        path.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
        print(f"[measure] wrote {path.relative_to(ROOT)} ({record['machine']['wall_s']} s)")
    sys.path.insert(0, str(ROOT / "scripts"))
    import docsgen

    docsgen.main(["readme"])
    if failed:
        print(f"[measure] failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
