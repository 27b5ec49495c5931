"""What to unfreeze, chosen on held-out families: the sweep's summary from reports written here."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vinenav.cli import main as cli
from vinenav.errors import DatasetError, OutputError
from vinenav.experiments.freeze_report import frozen_rank, summarise


def write(path: Path, data: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))


def depth_run(
    run: Path, depth: int, val: float, held_out: dict[str, list[list[int]]], seconds: float = 60.0
) -> None:
    folder = run / f"freeze_{depth}"
    write(
        folder / "metrics.json",
        {
            "val_accuracy": val,
            "best_epoch": 2,
            "history": [{}, {}, {}],
            "train_seconds": seconds,
            "trainable_parameters": 1000 * (depth + 2),
            "train_samples": 770,
        },
    )
    for name, confusion in held_out.items():
        n = sum(map(sum, confusion))
        write(folder / f"heldout_{name}.json", {"n": n, "confusion": confusion})


# Rows: truth left, center, right.
PROXY_A = [[8, 2, 0], [0, 10, 0], [0, 2, 8]]  # 26/30
PROXY_B = [[10, 0, 0], [0, 10, 0], [0, 1, 9]]  # 29/30
DORMANT_A = [[5, 5, 0], [0, 10, 0], [0, 5, 5]]  # 20/30
DORMANT_B = [[6, 4, 0], [0, 10, 0], [0, 4, 6]]  # 22/30


def test_frozen_rank_orders_the_whole_trunk_last() -> None:
    assert sorted([0, -1, 4, 2], key=frozen_rank) == [0, 2, 4, -1]


def test_the_choice_is_the_best_mean_held_out_accuracy(tmp_path: Path) -> None:
    # freeze 4 is best on validation (the training domain); freeze 2 on the held-out families.
    depth_run(tmp_path, 4, 0.90, {"proxy": PROXY_A, "dormant": DORMANT_A})
    depth_run(tmp_path, 2, 0.85, {"proxy": PROXY_B, "dormant": DORMANT_B})
    depth_run(tmp_path, -1, 0.60, {"proxy": DORMANT_A, "dormant": DORMANT_A})
    out = summarise(tmp_path)
    assert out == json.loads((tmp_path / "freeze.json").read_text())
    assert list(out["depths"]) == ["-1", "4", "2"]  # most frozen first
    assert out["held_out_families"] == ["dormant", "proxy"]
    two = out["depths"]["2"]
    assert two["held_out"]["proxy"]["accuracy"] == pytest.approx(29 / 30)
    assert two["held_out"]["dormant"]["recall"] == pytest.approx(
        {"left": 0.6, "center": 1.0, "right": 0.6}
    )
    assert two["held_out_mean_accuracy"] == pytest.approx((29 / 30 + 22 / 30) / 2)
    assert out["depths"]["4"]["held_out_mean_accuracy"] == pytest.approx((26 / 30 + 20 / 30) / 2)
    assert (two["epochs"], two["best_epoch"], two["trainable_parameters"]) == (3, 2, 4000)
    assert (out["choice"], out["choice_by_val"], out["agree"]) == (2, 4, False)


def test_a_tie_goes_to_the_more_frozen_depth(tmp_path: Path) -> None:
    depth_run(tmp_path, 0, 0.80, {"proxy": PROXY_A})
    depth_run(tmp_path, -1, 0.80, {"proxy": PROXY_A})
    depth_run(tmp_path, 4, 0.70, {"proxy": PROXY_A})
    out = summarise(tmp_path)
    assert (out["choice"], out["choice_by_val"], out["agree"]) == (-1, -1, True)


def test_every_depth_needs_the_same_families(tmp_path: Path) -> None:
    depth_run(tmp_path, 4, 0.9, {"proxy": PROXY_A, "dormant": DORMANT_A})
    depth_run(tmp_path, 2, 0.9, {"proxy": PROXY_B})
    with pytest.raises(DatasetError, match=r"freeze_2: held-out families \['proxy'\] differ"):
        summarise(tmp_path)


def test_missing_runs_and_reports_are_named(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"nowhere: no such folder \(RUN_DIR holds"):
        summarise(tmp_path / "nowhere")
    depth_run(tmp_path, 4, 0.9, {"proxy": PROXY_A})
    with pytest.raises(FileNotFoundError, match=r"needs at least two freeze_N run folders"):
        summarise(tmp_path)
    (tmp_path / "freeze_2").mkdir()
    with pytest.raises(FileNotFoundError, match=r"freeze_2/metrics.json: no training metrics"):
        summarise(tmp_path)
    depth_run(tmp_path, 2, 0.9, {})
    with pytest.raises(FileNotFoundError, match=r"freeze_2: no heldout_FAMILY.json"):
        summarise(tmp_path)
    write(tmp_path / "freeze_2" / "heldout_proxy.json", {"n": 3})
    with pytest.raises(DatasetError, match=r"heldout_proxy.json: no 'confusion'; expected a 'vin"):
        summarise(tmp_path)
    (tmp_path / "freeze_2" / "metrics.json").write_text("{")
    with pytest.raises(DatasetError, match=r"freeze_2/metrics.json: not JSON \(.*\); expected vi"):
        summarise(tmp_path)
    write(tmp_path / "freeze_2" / "metrics.json", {"val_accuracy": 0.5})
    with pytest.raises(DatasetError, match=r"metrics.json: no 'best_epoch', 'train_seconds', "):
        summarise(tmp_path)


def test_cli_prints_the_table_and_keeps_an_existing_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "run"
    depth_run(run, 4, 0.90, {"proxy": PROXY_A})
    depth_run(run, 2, 0.85, {"proxy": PROXY_B})
    out_json = tmp_path / "freeze_summary.json"
    assert cli.main(["experiment", "freeze", str(run), "--json", str(out_json)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed == [
        "freeze  4: val 0.900 | held out: proxy 0.867",
        "freeze  2: val 0.850 | held out: proxy 0.967",
        "choice (held out): freeze 2; by validation: freeze 4",
    ]
    assert json.loads(out_json.read_text())["choice"] == 2
    assert cli.main(["experiment", "freeze", str(run), "--json", str(out_json)]) == 1
    assert "pass --overwrite" in capsys.readouterr().err
    argv = ["experiment", "freeze", str(run), "--json", str(out_json), "--overwrite"]
    assert cli.main(argv) == 0


def test_an_existing_summary_is_kept_and_no_input_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    depth_run(tmp_path, 4, 0.90, {"proxy": PROXY_A})
    depth_run(tmp_path, 2, 0.85, {"proxy": PROXY_B})
    summarise(tmp_path)
    (tmp_path / "freeze.json").write_text("kept")
    with pytest.raises(OutputError, match=r"freeze.json exists; pass --overwrite to replace it"):
        summarise(tmp_path)
    assert (tmp_path / "freeze.json").read_text() == "kept"
    assert summarise(tmp_path, overwrite=True)["choice"] == 2
    # --json on a run's own metrics is refused even with --overwrite (never an input).
    metrics = tmp_path / "freeze_4" / "metrics.json"
    before = metrics.read_text()
    argv = ["experiment", "freeze", str(tmp_path), "--json", str(metrics), "--overwrite"]
    assert cli.main(argv) == 1
    assert "an input of this command" in capsys.readouterr().err
    assert metrics.read_text() == before
