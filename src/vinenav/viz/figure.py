"""The one matplotlib helper: a figure on the Agg backend (no display needed), saved and
closed in one place.

    with figure(path, 1, 2, figsize=(9, 3.5)) as (fig, (left, right)):
        left.plot(...)

matplotlib is imported only when a figure is made (it is an optional dependency).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vinenav.io.outputs import atomic_output

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend (files only, works without a display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@contextmanager
def figure(
    path: str | Path,
    nrows: int = 1,
    ncols: int = 1,
    *,
    dpi: int = 110,
    tight: bool = True,
    **subplots: Any,
) -> Iterator[tuple[Figure, Any]]:
    """``plt.subplots(nrows, ncols, **subplots)``; on leaving the block the figure is laid out
    (``tight_layout`` unless ``tight`` is False, e.g. with ``constrained_layout=True``), written
    to ``path`` (its folder created) and closed, also when the block raised."""
    plt = pyplot()
    fig, axes = plt.subplots(nrows, ncols, **subplots)
    try:
        yield fig, axes
        if tight:
            fig.tight_layout()
        # Saved under a temporary name and renamed (the output rule, vinenav.io.outputs):
        # the command that asked for the figure has claimed its path already.
        with atomic_output(path, overwrite=True) as temporary:
            fig.savefig(temporary, dpi=dpi)
    finally:
        plt.close(fig)
