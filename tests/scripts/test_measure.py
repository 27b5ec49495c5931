"""scripts/measure.py: what each measurement runs and what its file records."""

from __future__ import annotations

import os
import re
from types import ModuleType


def test_names_are_unique_and_cover_every_overview_row(
    measure: ModuleType, docsgen: ModuleType
) -> None:
    names = [m.name for m in measure.MEASUREMENTS]
    assert len(names) == len(set(names))
    assert {row.source for row in docsgen.ROWS} <= set(names)


def test_command_text_chains_the_set_up_steps(measure: ModuleType) -> None:
    m = measure.Measurement(
        "x", ("evaluate", "m.onnx", "--data", "d"), setup=(("dataset", "split", "d"),)
    )
    assert m.command_text() == "vinenav dataset split d && vinenav evaluate m.onnx --data d"
    quoted = measure.Measurement("y", ("sim", "--config", "my file.yaml"))
    assert quoted.command_text() == "vinenav sim --config 'my file.yaml'"


def test_picks_keep_the_measured_part(measure: ModuleType) -> None:
    bench = {
        "machine": {},
        "sections": {
            "depth": {"fps": 10.0, "accuracy": {"frames": 2}, "accuracy_paper_plain": {"frames": 2}}
        },
    }
    robustness = next(m for m in measure.MEASUREMENTS if m.name == "robustness")
    assert robustness.pick(bench) == {
        "accuracy": {"frames": 2},
        "accuracy_paper_plain": {"frames": 2},
    }
    depth = next(m for m in measure.MEASUREMENTS if m.name == "bench-depth")
    assert depth.pick(bench)["fps"] == 10.0
    sim = next(m for m in measure.MEASUREMENTS if m.name == "sim-quick")
    assert sim.pick({"command": "c", "machine": "m", "total": {}}) == {"total": {}}


def test_machine_and_commit_describe_this_checkout(measure: ModuleType) -> None:
    m = measure.machine()
    assert m["cores"] == os.cpu_count()
    assert m["load_average_before"] >= 0
    assert re.fullmatch(r"\d+\.\d+\.\d+", m["python"])
    c = measure.commit()
    assert re.fullmatch(r"[0-9a-f]{40}", c["sha"])
    assert isinstance(c["dirty"], bool)


def test_the_freeze_sweep_gives_every_depth_the_same_budget(measure: ModuleType) -> None:
    (m,) = [m for m in measure.MEASUREMENTS if m.name == "cnn-freeze"]
    trains = [s for s in m.setup if s[0] == "train"]
    assert [s[s.index("--freeze-blocks") + 1] for s in trains] == ["-1", "4", "2", "0"]

    def without(step: tuple[str, ...], *flags: str) -> tuple[str, ...]:
        out, skip = [], 0
        for a in step:
            if skip:
                skip -= 1
            elif a in flags:
                skip = 1
            else:
                out.append(a)
        return tuple(out)

    # Only the output folder, the depth and the feature cache differ (a cache of 4 copies
    # for 4 epochs gives each epoch a fresh augmented copy, as uncached training does).
    assert len({without(s, "--out", "--freeze-blocks", "--cache-copies") for s in trains}) == 1
    assert [("--cache-copies" in s) for s in trains] == [True, True, False, False]
    assert all(s[s.index("--epochs") + 1] == "4" for s in trains)
    evaluated = [s for s in m.setup if s[0] == "evaluate"]
    assert len(evaluated) == 8 and all("train" not in s[s.index("--data") + 1] for s in evaluated)
    assert m.argv == ("experiment", "freeze", f"{measure.HOLD_DATA}/freeze")
