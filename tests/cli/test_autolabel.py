"""``vinenav autolabel``: a short collection and the refusals."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vinenav.cli.main import main
from vinenav.datasets.layout import read_manifest


def test_refusals(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    base = ["autolabel", "--out", str(tmp_path / "a")]
    assert main([*base, "--vineyard", "moon", "--frames", "3"]) == 1
    # The simulator's dataclass bounds speak (no second check in the command).
    assert (
        "ERROR: sim.vineyard: 'moon' is not one of 'full_canopy', 'young_leaves'"
        in capsys.readouterr().err
    )
    assert main([*base, "--vineyard", "dormant", "--frames", "0"]) == 1
    assert "ERROR: --frames 0 must be positive" in capsys.readouterr().err
    assert main([*base, "--vineyard", "dormant", "--frames", "2", "--image-scale", "2"]) == 1
    assert "ERROR: sim.image_scale: 2.0 is above the maximum 1.0" in capsys.readouterr().err
    # The labeller's settings are the config file's 'autolabel:' section.
    bad = tmp_path / "vinenav.yaml"
    bad.write_text("autolabel:\n  center_fraction: 0.9\n")
    assert main([*base, "--vineyard", "dormant", "--frames", "2", "--config", str(bad)]) == 1
    assert (
        f"ERROR: {bad}: autolabel.center_fraction: 0.9 must be less than 0.5"
        in capsys.readouterr().err
    )
    assert main([*base, "--vineyard", "dormant", "--frames", "2", "--set", "perturb.rate_rad_s=3"])
    assert "ERROR: --set: perturb.rate_rad_s: 3.0 is above the maximum 2.0" in (
        capsys.readouterr().err
    )


@pytest.mark.sim
def test_a_short_collection_writes_the_data_set_and_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "auto"
    args = ["autolabel", "--vineyard", "dormant", "--frames", "3", "--out", str(out)]
    assert main([*args, "--image-scale", "0.25", "--seed", "1", "--no-progress"]) == 0
    assert "3 frames labelled" in capsys.readouterr().out
    report = json.loads((out / "autolabel.json").read_text())
    rows = read_manifest(out)
    assert report["labelled"] == len(rows) == 3
    assert report["labels"] == {
        k: sum(r.label == k for r in rows) for k in ("left", "center", "right")
    }
    assert report["wrong_share"] == sum(not r.correct for r in rows) / 3
    # Too few steps to label anything: a clear error, with what was done.
    capped = ["--image-scale", "0.25", "--max-steps", "2", "--no-progress"]
    assert main([*args[:-1], str(tmp_path / "few"), *capped]) == 1
    assert (
        "only 0 of 3 frames labelled within 2 steps (raise --max-steps)" in capsys.readouterr().err
    )
