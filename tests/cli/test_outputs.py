"""The output rule across the commands: an existing output is refused, before any work,
unless ``--overwrite`` is given (docs/CONTRACTS.md, "Outputs")."""

from __future__ import annotations

from pathlib import Path

import pytest

from vinenav.cli.main import main


@pytest.mark.parametrize(
    "argv",
    [
        ["sim", "--episodes", "1", "--json", "{out}"],
        ["bench", "--only", "depth", "--json", "{out}"],
        ["evaluate", "{tmp}/model.onnx", "--data", "{tmp}/data", "--json", "{out}"],
    ],
    ids=["sim", "bench", "evaluate"],
)
def test_an_existing_json_output_is_refused_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    out = tmp_path / "figures.json"
    out.write_text("mine")
    filled = [a.format(out=out, tmp=tmp_path) for a in argv]
    assert main(filled) == 1
    captured = capsys.readouterr()
    assert captured.err == f"ERROR: {out} exists; pass --overwrite to replace it\n"
    assert captured.out == ""  # nothing ran
    assert out.read_text() == "mine"


def test_a_sim_report_folder_keeps_what_it_holds(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    report = tmp_path / "report"
    report.mkdir()
    (report / "summary.json").write_text("mine")
    assert main(["sim", "--episodes", "1", "--report", str(report)]) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {report / 'summary.json'} exists; pass --overwrite to replace it\n"
    )
    assert (report / "summary.json").read_text() == "mine"
