"""The output rule: nothing existing is replaced without ``overwrite``, no input ever is, and
outputs appear whole or not at all."""

from __future__ import annotations

from pathlib import Path

import pytest

from vinenav.errors import OutputError
from vinenav.io.outputs import atomic_output, claim_output, claim_outputs, write_text


def test_a_new_path_is_claimed(tmp_path: Path) -> None:
    assert claim_output(tmp_path / "new.json") == tmp_path / "new.json"


@pytest.mark.parametrize("make", ["file", "folder"])
def test_an_existing_path_needs_overwrite(tmp_path: Path, make: str) -> None:
    path = tmp_path / "x"
    path.mkdir() if make == "folder" else path.write_text("mine")
    with pytest.raises(OutputError, match=rf"^{path} exists; pass --overwrite to replace it$"):
        claim_output(path)
    assert claim_output(path, overwrite=True) == path


def test_an_input_is_refused_even_with_overwrite(tmp_path: Path) -> None:
    rec = tmp_path / "rec"
    (rec / "sub").mkdir(parents=True)
    with pytest.raises(OutputError, match=rf"^{rec} is the input of this command"):
        claim_output(rec, overwrite=True, inputs=[rec])
    with pytest.raises(OutputError, match=rf"^{rec / 'sub' / 'a.csv'} is inside {rec}, an input"):
        claim_output(rec / "sub" / "a.csv", overwrite=True, inputs=[None, rec])
    with pytest.raises(OutputError, match=rf"^{tmp_path} holds {rec}, an input"):
        claim_output(tmp_path, overwrite=True, inputs=[rec])
    # The same file through another spelling or a symbolic link is still the input.
    (tmp_path / "link").symlink_to(rec)
    with pytest.raises(OutputError, match=r"is the input of this command"):
        claim_output(tmp_path / "link", overwrite=True, inputs=[tmp_path / "sub" / ".." / "rec"])


def test_two_outputs_may_not_be_one_path(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match=r"a.png is given twice as an output"):
        claim_outputs([tmp_path / "a.png", None, tmp_path / "." / "a.png"])


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "summary.json"
    path.write_text("old")
    with (
        pytest.raises(RuntimeError, match="crash"),
        atomic_output(path, overwrite=True) as temporary,
    ):
        temporary.write_text("half")
        assert temporary.parent == tmp_path and temporary.name.startswith(".summary.")
        assert temporary.suffix == ".json"  # OpenCV picks formats by the suffix
        raise RuntimeError("crash")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_the_new_output_appears_only_when_complete(tmp_path: Path) -> None:
    path = tmp_path / "out.txt"
    with atomic_output(path) as temporary:
        temporary.write_text("new")
        assert not path.exists()
    assert path.read_text() == "new"
    assert write_text(path, "newer", overwrite=True) == path
    assert path.read_text() == "newer"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_a_folder_replaces_a_folder_as_a_whole(tmp_path: Path) -> None:
    path = tmp_path / "commands"
    (path / "sub").mkdir(parents=True)
    (path / "notes.txt").write_text("notes")
    with atomic_output(path, overwrite=True) as temporary:
        temporary.mkdir()
        (temporary / "metadata.yaml").write_text("m")
    assert sorted(p.name for p in path.iterdir()) == ["metadata.yaml"]
    assert [p.name for p in tmp_path.iterdir()] == ["commands"]


def test_a_path_that_appears_during_the_write_is_not_replaced(tmp_path: Path) -> None:
    path = tmp_path / "late.csv"
    with pytest.raises(OutputError, match=r"late.csv exists"), atomic_output(path) as temporary:
        temporary.write_text("ours")
        path.write_text("someone else's")
    assert path.read_text() == "someone else's"
    assert [p.name for p in tmp_path.iterdir()] == ["late.csv"]
