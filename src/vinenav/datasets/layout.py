"""The image data-set layout shared by every producer (videos, simulator, the robot's
auto-labeller) and the trainer.

Layout::

    DIR/
      left/*.png  center/*.png  right/*.png
      manifest.csv

``manifest.csv`` has the columns of :data:`MANIFEST_COLUMNS`; ``path`` is relative to DIR.
``source`` says where a frame came from (``video``, ``sim``, ``auto``), ``domain`` the
vineyard type, ``split`` one of ``train``/``val``/``test`` (or empty before splitting),
``yaw_deg`` the camera's yaw relative to the row when known (simulator), ``d_px`` the
depth layer's window offset for auto-labelled frames, ``time_s`` the capture time.
Numpy/OpenCV only: the robot writes it without torch.
"""

from __future__ import annotations

import csv
import hashlib
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path, PurePosixPath, PureWindowsPath

import numpy as np

from vinenav.core.types import LABELS
from vinenav.errors import DatasetError
from vinenav.io.outputs import atomic_output

MANIFEST = "manifest.csv"
SPLITS = ("train", "val", "test")
#: Frames with no vineyard row in view (headland, a wall, the sky, a person filling the view):
#: ``source`` ood, kept in ``ood/``; their label column is a placeholder (``center``), training
#: gives them a uniform target over the classes and evaluation reports them apart.
OOD_SOURCE = "ood"
OOD_DIR = "ood"


@dataclass(frozen=True)
class Sample:
    path: str
    label: str
    source: str
    domain: str = ""
    split: str = ""
    yaw_deg: float | None = None
    d_px: float | None = None
    time_s: float | None = None
    correct: bool | None = None  # auto-labels: whether the simulator's truth agrees

    def __post_init__(self) -> None:
        if self.label not in LABELS:
            raise DatasetError(f"label {self.label!r} is not one of {', '.join(LABELS)}")
        if self.split not in ("", *SPLITS):
            raise DatasetError(f"split {self.split!r} is not one of {', '.join(SPLITS)}")


def is_ood(sample: Sample) -> bool:
    """Whether ``sample`` is an out-of-distribution frame (no row to classify)."""
    return sample.source == OOD_SOURCE


MANIFEST_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(Sample))


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def write_manifest(root: str | Path, samples: Iterable[Sample]) -> Path:
    """Write (replace) ``root/manifest.csv``, under a temporary name renamed into place
    (vinenav.io.outputs): a crash leaves the old manifest or the new one, never half."""
    path = Path(root) / MANIFEST
    with (
        atomic_output(path, overwrite=True) as temporary,
        temporary.open("w", newline="", encoding="utf-8") as fh,
    ):
        writer = csv.writer(fh)
        writer.writerow(MANIFEST_COLUMNS)
        for s in samples:
            writer.writerow([_cell(v) for v in asdict(s).values()])
    return path


def append_manifest(root: str | Path, samples: Iterable[Sample]) -> Path:
    """Append rows to ``root/manifest.csv``, creating it with a header if needed."""
    path = Path(root) / MANIFEST
    new = not path.exists()
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        if new:
            writer.writerow(MANIFEST_COLUMNS)
        for s in samples:
            writer.writerow([_cell(v) for v in asdict(s).values()])
    return path


def _parse(name: str, text: str) -> object:
    if name in ("yaw_deg", "d_px", "time_s"):
        return float(text) if text else None
    if name == "correct":
        return None if text == "" else text == "1"
    return text


def escape(root: Path, rel: str) -> str | None:
    """Why the manifest path ``rel`` leaves the data-set folder ``root``, or None if it stays
    inside: an absolute path, a ``..`` component, or a symlink whose target is elsewhere."""
    if not rel:
        return "an empty path"
    if PurePosixPath(rel).is_absolute() or PureWindowsPath(rel).anchor:  # /x, C:\x, C:x, \\h\s
        return "an absolute path"
    if ".." in PurePosixPath(rel.replace("\\", "/")).parts:
        return "a '..' component"
    inside = root.resolve()
    target = (inside / rel).resolve()  # follows every symlink on the way
    if not target.is_relative_to(inside):
        return f"a symlink to {target}; share images between data sets with hard links, cp -al"
    return None


def read_manifest(root: str | Path) -> list[Sample]:
    """Read ``root/manifest.csv``; errors name the file and the line. Every row's path must
    stay inside ``root`` (see :func:`escape`): a crafted manifest cannot make training,
    evaluation or hashing read files elsewhere."""
    path = Path(root) / MANIFEST
    if not path.exists():
        raise FileNotFoundError(f"{path}: no manifest (is {root} a vinenav data set?)")
    out: list[Sample] = []
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        missing = set(MANIFEST_COLUMNS) - set(reader.fieldnames or ())
        if missing - {"correct", "time_s", "d_px", "yaw_deg"}:
            raise DatasetError(f"{path}: missing columns {', '.join(sorted(missing))}")
        for lineno, row in enumerate(reader, start=2):
            try:
                kw = {k: _parse(k, row.get(k) or "") for k in MANIFEST_COLUMNS}
                sample = Sample(**kw)  # type: ignore[arg-type]
            except ValueError as exc:
                raise DatasetError(f"{path}:{lineno}: {exc}") from exc
            why = escape(Path(root), sample.path)
            if why is not None:
                raise DatasetError(
                    f"{path}:{lineno}: path {sample.path!r} leaves the data set ({why}); "
                    "rows must be relative paths inside its folder"
                )
            out.append(sample)
    return out


def random_split(
    samples: Sequence[Sample], seed: int, fractions: tuple[float, float, float] = (0.70, 0.15, 0.15)
) -> list[Sample]:
    """The paper's random split (70/15/15 by default), stratified by label, seeded."""
    if abs(sum(fractions) - 1.0) > 1e-9 or min(fractions) < 0:
        raise DatasetError(f"split fractions {fractions} must be non-negative and sum to 1")
    rng = np.random.default_rng(seed)
    result = list(samples)
    for label in LABELS:
        idx = [i for i, s in enumerate(result) if s.label == label]
        order = rng.permutation(len(idx))
        n_train = round(fractions[0] * len(idx))
        n_val = round(fractions[1] * len(idx))
        for rank, j in enumerate(order):
            split = "train" if rank < n_train else "val" if rank < n_train + n_val else "test"
            result[idx[j]] = replace(result[idx[j]], split=split)
    return result


def domain_split(
    samples: Sequence[Sample], train_domain: str, seed: int, val_fraction: float = 0.15
) -> list[Sample]:
    """Cross-domain split: ``train_domain`` is split into train/val, every other domain is test."""
    domains = sorted({s.domain for s in samples})
    if train_domain not in domains:
        raise DatasetError(
            f"domain {train_domain!r} not in the data set (has: {', '.join(domains)})"
        )
    rng = np.random.default_rng(seed)
    result = list(samples)
    own = [i for i, s in enumerate(result) if s.domain == train_domain]
    order = rng.permutation(len(own))
    n_val = round(val_fraction * len(own))
    for rank, j in enumerate(order):
        result[own[j]] = replace(result[own[j]], split="val" if rank < n_val else "train")
    for i, s in enumerate(result):
        if s.domain != train_domain:
            result[i] = replace(s, split="test")
    return result


def data_hash(root: str | Path, samples: Sequence[Sample]) -> str:
    """SHA-256 over the manifest rows and the image bytes: identifies the training data."""
    h = hashlib.sha256()
    for s in sorted(samples, key=lambda s: s.path):
        h.update(f"{s.path},{s.label},{s.split}\n".encode())
        h.update((Path(root) / s.path).read_bytes())
    return h.hexdigest()
