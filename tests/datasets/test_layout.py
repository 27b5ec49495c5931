"""The shared data-set layout: manifest round trip, splits, hash, errors."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from vinenav.datasets.layout import (
    MANIFEST_COLUMNS,
    Sample,
    append_manifest,
    data_hash,
    domain_split,
    random_split,
    read_manifest,
    write_manifest,
)
from vinenav.errors import DatasetError


def _samples(n_per_class: int, domain: str = "a") -> list[Sample]:
    return [
        Sample(path=f"{lab}/{domain}_{i}.png", label=lab, source="sim", domain=domain)
        for lab in ("left", "center", "right")
        for i in range(n_per_class)
    ]


def test_manifest_round_trip_keeps_optional_columns(tmp_path: Path) -> None:
    rows = [
        Sample("left/1.png", "left", "auto", "full_canopy", "train", 44.5, 81.0, 12.25, True),
        Sample("center/2.png", "center", "video", "", "", None, None, None, None),
    ]
    write_manifest(tmp_path, rows)
    header = (tmp_path / "manifest.csv").read_text().splitlines()[0]
    assert header == ",".join(MANIFEST_COLUMNS)
    assert read_manifest(tmp_path) == rows


def test_append_creates_header_once(tmp_path: Path) -> None:
    append_manifest(tmp_path, _samples(1)[:1])
    append_manifest(tmp_path, _samples(1)[1:])
    lines = (tmp_path / "manifest.csv").read_text().splitlines()
    assert len(lines) == 4  # header + 3 rows
    assert len(read_manifest(tmp_path)) == 3


def test_bad_label_names_line(tmp_path: Path) -> None:
    write_manifest(tmp_path, _samples(1))
    manifest = tmp_path / "manifest.csv"
    manifest.write_text(manifest.read_text().replace("right/a_0.png,right", "right/a_0.png,up"))
    expected = r"manifest.csv:4: label 'up' is not one of left, center, right"
    with pytest.raises(ValueError, match=expected):
        read_manifest(tmp_path)


def test_missing_manifest_is_explained(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no manifest"):
        read_manifest(tmp_path)


def test_random_split_is_70_15_15_per_class_and_seeded() -> None:
    samples = _samples(20)
    a = random_split(samples, seed=3)
    b = random_split(samples, seed=3)
    c = random_split(samples, seed=4)
    assert a == b
    assert a != c
    counts = Counter((s.label, s.split) for s in a)
    for lab in ("left", "center", "right"):
        assert (counts[(lab, "train")], counts[(lab, "val")], counts[(lab, "test")]) == (14, 3, 3)


def test_random_split_rejects_bad_fractions() -> None:
    with pytest.raises(ValueError, match="must be non-negative and sum to 1"):
        random_split(_samples(2), seed=0, fractions=(0.5, 0.5, 0.5))


def test_domain_split_tests_on_other_domains() -> None:
    samples = _samples(10, "a") + _samples(10, "b") + _samples(10, "c")
    out = domain_split(samples, "a", seed=0, val_fraction=0.2)
    assert {s.split for s in out if s.domain != "a"} == {"test"}
    own = Counter(s.split for s in out if s.domain == "a")
    assert own == {"train": 24, "val": 6}
    with pytest.raises(ValueError, match=r"domain 'z' not in the data set \(has: a, b, c\)"):
        domain_split(samples, "z", seed=0)


def test_data_hash_changes_with_image_bytes(tmp_path: Path) -> None:
    samples = _samples(1)
    for s in samples:
        (tmp_path / s.path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / s.path).write_bytes(b"x")
    h1 = data_hash(tmp_path, samples)
    (tmp_path / samples[0].path).write_bytes(b"y")
    assert data_hash(tmp_path, samples) != h1
    assert len(h1) == 64


# -- rows confined to the data-set folder (reliability review, finding 13) ----------------


def _manifest_with(root: Path, path: str) -> Path:
    """A data set whose third row is ``path`` (the others are ordinary)."""
    rows = _samples(1)
    rows[2] = Sample(path=path, label="right", source="sim")
    write_manifest(root, rows)
    return root / "manifest.csv"


@pytest.mark.parametrize(
    ("path", "why"),
    [
        ("../outside_secret.png", "a '..' component"),
        ("left/../../outside.png", "a '..' component"),
        ("left\\..\\..\\outside.png", "a '..' component"),
        ("/etc/passwd", "an absolute path"),
        ("C:\\data\\x.png", "an absolute path"),
        ("", "an empty path"),
    ],
)
def test_rows_leaving_the_data_set_are_refused(tmp_path: Path, path: str, why: str) -> None:
    manifest = _manifest_with(tmp_path / "set", path)
    with pytest.raises(DatasetError) as info:
        read_manifest(tmp_path / "set")
    assert str(info.value) == (
        f"{manifest}:4: path {path!r} leaves the data set ({why}); "
        "rows must be relative paths inside its folder"
    )


def test_a_symlink_out_of_the_data_set_is_refused(tmp_path: Path) -> None:
    secret = tmp_path / "secret.png"
    secret.write_bytes(b"not yours")
    root = tmp_path / "set"
    (root / "right").mkdir(parents=True)
    (root / "right" / "a_0.png").symlink_to(secret)
    manifest = _manifest_with(root, "right/a_0.png")
    with pytest.raises(
        DatasetError,
        match=rf"^{manifest}:4: path 'right/a_0.png' leaves the data set \(a symlink to "
        rf"{secret}; share images between data sets with hard links, cp -al\); rows must be",
    ):
        read_manifest(root)


def test_symlinks_and_dots_inside_the_data_set_are_fine(tmp_path: Path) -> None:
    root = tmp_path / "set"
    (root / "right").mkdir(parents=True)
    (root / "right" / "real.png").write_bytes(b"png")
    (root / "right" / "a_0.png").symlink_to(root / "right" / "real.png")
    _manifest_with(root, "right/a_0.png")
    assert read_manifest(root)[2].path == "right/a_0.png"
    _manifest_with(root, "./right/real.png")
    assert read_manifest(root)[2].path == "./right/real.png"
    # The folder itself may be reached through a symlink.
    (tmp_path / "alias").symlink_to(root)
    assert len(read_manifest(tmp_path / "alias")) == 3
