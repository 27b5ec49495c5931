"""The cross-domain split with a share of the data."""

from __future__ import annotations

import logging
from collections import Counter

import pytest

from vinenav.datasets.layout import Sample
from vinenav.datasets.splits import share_domain_split
from vinenav.errors import DatasetError

LABELS = ("left", "center", "right")


def samples(per_domain: int = 30) -> list[Sample]:
    return [
        Sample(f"{d}_{i}.png", LABELS[i % 3], "sim", d)
        for d in ("a", "b", "c", "d", "e")
        for i in range(per_domain)
    ]


def test_share_keeps_18_percent_of_all_balanced() -> None:
    out = share_domain_split(samples(), "a", seed=3, share=0.18)
    used = [s for s in out if s.domain == "a" and s.split]
    assert len(used) == 27  # 0.18 * 150
    assert Counter(s.label for s in used) == {"left": 9, "center": 9, "right": 9}
    assert all(s.split == "test" for s in out if s.domain != "a")
    assert sum(1 for s in out if s.domain == "a" and not s.split) == 3


def test_without_share_the_whole_domain_trains() -> None:
    out = share_domain_split(samples(), "b", seed=0)
    splits = Counter(s.split for s in out if s.domain == "b")
    assert splits == {"train": 26, "val": 4}  # 0.15 * 30 = 4.5, rounded half to even: 4
    assert all(s.split == "test" for s in out if s.domain != "b")


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"share": 1.5}, r"^share must be in \(0, 1\), got 1.5$"),
        ({"val_fraction": 1.0}, r"^val_fraction must be in \[0, 1\), got 1.0$"),
        ({"train_domain": "z"}, "domain 'z' not in the data set"),
    ],
)
def test_errors(kw: dict[str, object], message: str) -> None:
    args: dict[str, object] = {"train_domain": "a", "seed": 0, **kw}
    with pytest.raises(DatasetError, match=message):
        share_domain_split(samples(), **args)  # type: ignore[arg-type]


def test_share_larger_than_the_domain_uses_all_of_it(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING, logger="vinenav.datasets.splits"):
        out = share_domain_split(samples(), "a", seed=0, share=0.5)
    assert all(s.split for s in out)
    assert caplog.messages == [
        "domain 'a' has 30 samples, fewer than 50% of 150: using all of them"
    ]
