"""Commands as CSV: one row per planner decision (the log a replay or a run leaves behind)."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TextIO

from vinenav.core.types import Command

CSV_COLUMNS: tuple[str, ...] = ("stamp", "linear", "angular", "source", "reason", "d_px")


@dataclass(frozen=True)
class CommandRow:
    stamp: float
    linear: float
    angular: float
    source: str
    reason: str
    d_px: float | None


class CommandLog:
    """Writes commands as CSV rows to a file, or to an open stream (stdout)."""

    def __init__(self, target: str | Path | TextIO) -> None:
        if isinstance(target, (str, Path)):
            path = Path(target)
            path.parent.mkdir(parents=True, exist_ok=True)
            self._fh: TextIO = path.open("w", newline="", encoding="utf-8")
            self._own = True
        else:
            self._fh, self._own = target, False
        self._writer = csv.writer(self._fh)
        self._writer.writerow(CSV_COLUMNS)
        self.rows = 0

    def write(self, stamp_s: float, cmd: Command) -> None:
        d = "" if cmd.d_px is None else f"{cmd.d_px:.2f}"
        self._writer.writerow(
            [
                f"{stamp_s:.6f}",
                f"{cmd.linear_m_s:.6f}",
                f"{cmd.angular_rad_s:.6f}",
                cmd.source.value,
                cmd.reason,
                d,
            ]
        )
        self.rows += 1
        if not self._own:
            self._fh.flush()  # a live run's log is read while it runs

    def close(self) -> None:
        if self._own:
            self._fh.close()
        else:
            self._fh.flush()

    def __enter__(self) -> CommandLog:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def read_commands_csv(path: str | Path) -> list[CommandRow]:
    """The rows of a commands CSV; errors name the file and line."""
    path = Path(path)
    out: list[CommandRow] = []
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        if tuple(reader.fieldnames or ()) != CSV_COLUMNS:
            raise ValueError(
                f"{path}: columns {reader.fieldnames} are not {', '.join(CSV_COLUMNS)}"
            )
        for lineno, row in enumerate(reader, start=2):
            try:
                out.append(
                    CommandRow(
                        float(row["stamp"]),
                        float(row["linear"]),
                        float(row["angular"]),
                        row["source"],
                        row["reason"],
                        float(row["d_px"]) if row["d_px"] else None,
                    )
                )
            except ValueError as exc:
                raise ValueError(f"{path}:{lineno}: {exc}") from exc
    return out
