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


# -- the rule in every command that writes files: an earlier output is refused before any work
# (no model, data set or simulator is needed to get there), and an input is never an output.


def test_train_keeps_an_earlier_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "model.safetensors").write_text("my weights")
    assert main(["train", "--data", str(tmp_path / "no_data"), "--out", str(run)]) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {run / 'model.safetensors'} exists; pass --overwrite to replace it\n"
    )
    assert (run / "model.safetensors").read_text() == "my weights"


def test_train_never_writes_the_checkpoint_it_fine_tunes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "model.safetensors").write_text("my weights")
    argv = ["train", "--data", str(tmp_path / "d"), "--finetune", str(run), "--out", str(run)]
    assert main([*argv, "--overwrite"]) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {run / 'model.safetensors'} is the input of this command; "
        "write the output elsewhere\n"
    )
    assert (run / "model.safetensors").read_text() == "my weights"


def test_export_keeps_an_earlier_model(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "edge"
    out.mkdir()
    (out / "model_int8.json").write_text("my sidecar")
    argv = ["export", str(tmp_path / "run"), "--out", str(out), "--int8"]
    assert main(argv) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {out / 'model_int8.json'} exists; pass --overwrite to replace it\n"
    )
    assert (out / "model_int8.json").read_text() == "my sidecar"


def test_compare_keeps_an_earlier_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "compare.md").write_text("my table")
    argv = ["compare", "--no-train", "--archs", "mobilenetv1_100", "--out", str(tmp_path)]
    assert main(argv) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {tmp_path / 'compare.md'} exists; pass --overwrite to replace it\n"
    )
    assert (tmp_path / "compare.md").read_text() == "my table"
    assert main([*argv, "--overwrite"]) == 0  # counting only: the table is replaced
    assert (tmp_path / "compare.md").read_text().startswith("| network |")


def test_explain_keeps_earlier_maps_and_refuses_two_images_on_one_name(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "x"
    out.mkdir()
    (out / "a_f_gradcam.png").write_text("mine")
    images = [tmp_path / "a" / "f.png", tmp_path / "b" / "a" / "f.png"]
    assert main(["explain", str(tmp_path / "m"), str(images[0]), "--out", str(out)]) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {out / 'a_f_gradcam.png'} exists; pass --overwrite to replace it\n"
    )
    # a/f.png and b/a/f.png both make a_f_*.png: the second would overwrite the first
    argv = ["explain", str(tmp_path / "m"), *map(str, images), "--out", str(out), "--overwrite"]
    assert main(argv) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {out / 'a_f_gradcam.png'} is given twice as an output "
        f"(also as {out / 'a_f_gradcam.png'})\n"
    )
    assert (out / "a_f_gradcam.png").read_text() == "mine"


def test_samples_keeps_earlier_pngs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "a_centred_rgb.png").write_text("mine")
    assert main(["samples", str(tmp_path)]) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {tmp_path / 'a_centred_rgb.png'} exists; pass --overwrite to replace it\n"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_centred_rgb.png"]  # none written
    assert main(["samples", str(tmp_path), "--overwrite"]) == 0
    assert (tmp_path / "a_centred_rgb.png").read_bytes()[:4] == b"\x89PNG"


def test_dataset_from_video_keeps_the_frames_of_an_earlier_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import cv2
    import numpy as np

    from vinenav.datasets.layout import read_manifest

    video = tmp_path / "v.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (64, 48))
    for i in range(4):
        writer.write(np.full((48, 64, 3), 60 * i, np.uint8))
    writer.release()
    out = tmp_path / "ds"
    argv = ["dataset", "from-video", str(video), "--label", "left", "--out", str(out)]
    argv += ["--every", "2"]
    assert main(argv) == 0
    capsys.readouterr()
    first = {p.name: p.read_bytes() for p in (out / "left").iterdir()}
    assert sorted(first) == ["v_000000.png", "v_000002.png"]  # the first of each flat pair
    # the second run would write the same names: refused before the video is read
    assert main(argv) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {out} already holds 2 frame(s) of v.avi (left/v_000000.png ...); "
        "pass --overwrite to replace it\n"
    )
    assert {p.name: p.read_bytes() for p in (out / "left").iterdir()} == first
    # --overwrite replaces them, and their manifest rows (no duplicates)
    assert main([*argv, "--overwrite"]) == 0
    assert sorted(s.path for s in read_manifest(out)) == [f"left/{n}" for n in sorted(first)]


@pytest.mark.sim
def test_autolabel_keeps_an_earlier_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "autolabel.json").write_text("mine")
    argv = ["autolabel", "--vineyard", "dormant", "--frames", "2", "--out", str(tmp_path)]
    assert main(argv) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {tmp_path / 'autolabel.json'} exists; pass --overwrite to replace it\n"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["autolabel.json"]  # nothing ran


@pytest.mark.sim
def test_dataset_synth_refuses_an_existing_data_set_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "manifest.csv").write_text("mine")
    assert main(["dataset", "synth", "--out", str(tmp_path), "--n", "3"]) == 1
    assert capsys.readouterr().err == (
        f"ERROR: {tmp_path / 'manifest.csv'} exists: "
        "give 'dataset synth' a new or empty folder, or --overwrite\n"
    )
    assert (tmp_path / "manifest.csv").read_text() == "mine"


@pytest.mark.sim
def test_dataset_synth_overwrite_replaces_the_data_set(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("mujoco")
    (tmp_path / "manifest.csv").write_text("mine")
    (tmp_path / "notes.txt").write_text("kept")
    args = ["dataset", "synth", "--out", str(tmp_path), "--n", "3", "--size", "24", "32"]
    assert main([*args, "--vineyard", "dormant", "--overwrite"]) == 0
    out = capsys.readouterr().out
    assert f"--overwrite: removed {tmp_path / 'manifest.csv'}" in out
    assert "wrote 3 frames" in out
    rows = (tmp_path / "manifest.csv").read_text().splitlines()
    assert rows[0].startswith("path,label") and len(rows) == 4
    assert (tmp_path / "notes.txt").read_text() == "kept"  # only what it writes is replaced
