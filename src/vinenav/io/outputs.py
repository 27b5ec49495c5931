"""The one output rule of every command that writes files: nothing is lost.

* An existing path is never deleted or overwritten unless the user passed ``--overwrite``.
* An input of the same command is never written, even with ``--overwrite``: an output path
  that is an input, holds one (a folder around it) or lies inside one (a rosbag2 directory
  read by the command) is refused.
* Outputs are written under a temporary name beside the target and renamed into place when
  complete, so a crash leaves the old file (or nothing) or the complete new one, never half.

A command checks all its outputs with :func:`claim_output` before any work, so a refusal
costs nothing, and writes each through :func:`atomic_output` (or a writer that uses it).
A folder named by ``--out`` is a place for outputs, not an output: it may exist and hold
other files; the files the command writes into it are the outputs.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import uuid
from collections.abc import Iterable, Iterator
from pathlib import Path

from vinenav.errors import OutputError

__all__ = [
    "OVERWRITE_HINT",
    "atomic_output",
    "claim_output",
    "claim_outputs",
    "replace_path",
    "temporary_beside",
    "write_bytes",
    "write_text",
]

#: What every "exists" refusal tells the user to do.
OVERWRITE_HINT = "pass --overwrite to replace it"

PathLike = str | os.PathLike[str]


def _resolved(path: PathLike) -> Path:
    # strict=False: outputs usually do not exist yet; symlinks to an input still resolve to it.
    return Path(path).expanduser().resolve()


def _within(inner: Path, outer: Path) -> bool:
    return inner == outer or outer in inner.parents


def claim_output(
    path: PathLike, *, overwrite: bool = False, inputs: Iterable[PathLike | None] = ()
) -> Path:
    """``path`` if the command may write it, else :class:`OutputError` (see the module rule).

    ``inputs`` are the paths the command reads (``None`` entries are skipped, so optional
    inputs can be passed as they are)."""
    out = Path(path)
    target = _resolved(out)
    for given in inputs:
        if given is None:
            continue
        source = _resolved(given)
        if target == source:
            raise OutputError(f"{out} is the input of this command; write the output elsewhere")
        if _within(source, target):
            raise OutputError(
                f"{out} holds {given}, an input of this command; write the output elsewhere"
            )
        if _within(target, source):
            raise OutputError(
                f"{out} is inside {given}, an input of this command; write the output elsewhere"
            )
    if (out.exists() or out.is_symlink()) and not overwrite:
        raise OutputError(f"{out} exists; {OVERWRITE_HINT}")
    return out


def claim_outputs(
    paths: Iterable[PathLike | None],
    *,
    overwrite: bool = False,
    inputs: Iterable[PathLike | None] = (),
) -> list[Path]:
    """:func:`claim_output` for each path (``None`` skipped); two outputs may not be the same."""
    ins = list(inputs)
    seen: dict[Path, Path] = {}
    out = []
    for path in paths:
        if path is None:
            continue
        claimed = claim_output(path, overwrite=overwrite, inputs=ins)
        key = _resolved(claimed)
        if key in seen:
            raise OutputError(f"{claimed} is given twice as an output (also as {seen[key]})")
        seen[key] = claimed
        out.append(claimed)
    return out


def temporary_beside(path: Path, tag: str) -> Path:
    """A fresh hidden name in ``path``'s folder (``.STEM.TAG-PID-RANDOM.SUFFIX``)."""
    # Same folder, so the final rename never crosses a file system; hidden, so a listing of
    # the folder during the run does not show a half-written output under the real name.
    # The suffix stays last: OpenCV picks the image or video format by it.
    unique = f"{tag}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    return path.with_name(f".{path.stem}.{unique}{path.suffix}")


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


def replace_path(temporary: Path, path: Path) -> None:
    """Move the finished ``temporary`` (file or folder) to ``path``, replacing what is there.

    A file replacing a file is one atomic rename. Otherwise the old entry is first renamed
    aside, the new one renamed in, and only then is the old one removed (a crash in between
    leaves the old one under a hidden name beside the target, not lost)."""
    if not path.exists() and not path.is_symlink():
        os.replace(temporary, path)
        return
    if temporary.is_file() and path.is_file() and not path.is_symlink():
        os.replace(temporary, path)
        return
    old = temporary_beside(path, "old")
    os.replace(path, old)
    try:
        os.replace(temporary, path)
    except BaseException:
        os.replace(old, path)  # put the old one back
        raise
    _remove(old)


@contextlib.contextmanager
def atomic_output(
    path: PathLike, *, overwrite: bool = False, inputs: Iterable[PathLike | None] = ()
) -> Iterator[Path]:
    """A temporary path beside ``path`` to write (as a file or a folder); on success it is
    renamed to ``path``, on an exception removed. The claim is checked again at the start
    (the path may have appeared since the command's first check)."""
    target = claim_output(path, overwrite=overwrite, inputs=inputs)
    target.parent.mkdir(parents=True, exist_ok=True)
    temporary = temporary_beside(target, "partial")
    try:
        yield temporary
    except BaseException:
        _remove(temporary)
        raise
    if not temporary.exists():
        return  # the writer wrote nothing (e.g. no video frames): nothing to put in place
    # Checked again: something may have been created at the target while we wrote.
    try:
        claim_output(target, overwrite=overwrite)
        replace_path(temporary, target)
    except BaseException:
        _remove(temporary)
        raise


def write_text(
    path: PathLike,
    text: str,
    *,
    overwrite: bool = False,
    inputs: Iterable[PathLike | None] = (),
) -> Path:
    """Write a text file (UTF-8) by the output rule; returns its path."""
    with atomic_output(path, overwrite=overwrite, inputs=inputs) as temporary:
        temporary.write_text(text, encoding="utf-8")
    return Path(path)


def write_bytes(
    path: PathLike,
    data: bytes,
    *,
    overwrite: bool = False,
    inputs: Iterable[PathLike | None] = (),
) -> Path:
    """Write a binary file (e.g. an encoded PNG) by the output rule; returns its path."""
    with atomic_output(path, overwrite=overwrite, inputs=inputs) as temporary:
        temporary.write_bytes(data)
    return Path(path)
