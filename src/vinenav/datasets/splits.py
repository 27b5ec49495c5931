"""The cross-domain split: train on (a share of) one vineyard type, test on the others."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from vinenav.datasets.layout import Sample, domain_split
from vinenav.errors import DatasetError

log = logging.getLogger(__name__)


def share_domain_split(
    samples: Sequence[Sample],
    train_domain: str,
    seed: int,
    share: float | None = None,
    val_fraction: float = 0.15,
) -> list[Sample]:
    """:func:`~vinenav.datasets.layout.domain_split`, optionally keeping only ``share`` of
    all samples
    for train+val (the paper: one vineyard type, 18 % of the data); the train domain's
    other samples get an empty split and are not used."""
    if share is not None and not 0.0 < share < 1.0:
        raise DatasetError(f"share must be in (0, 1), got {share}")
    if not 0.0 <= val_fraction < 1.0:
        raise DatasetError(f"val_fraction must be in [0, 1), got {val_fraction}")
    result = domain_split(samples, train_domain, seed, val_fraction)
    if share is None:
        return result
    own = [i for i, s in enumerate(result) if s.domain == train_domain]
    want = round(share * len(result))
    if want > len(own):
        log.warning(
            "domain %r has %d samples, fewer than %s of %d: using all of them",
            train_domain,
            len(own),
            f"{share:.0%}",
            len(result),
        )
        return result
    # Stratified by label so the kept share stays balanced.
    rng = np.random.default_rng(seed + 1)
    keep: set[int] = set()
    labels = sorted({result[i].label for i in own})
    for k, label in enumerate(labels):
        idx = [i for i in own if result[i].label == label]
        n = round(want * (k + 1) / len(labels)) - round(want * k / len(labels))
        keep.update(int(idx[j]) for j in rng.permutation(len(idx))[: min(n, len(idx))])
    for i in own:
        if i not in keep:
            result[i] = replace(result[i], split="")
    return result
