"""What can still be read from an mcap file cut short (a recorder killed, a disk full).

rosbags needs an mcap's footer and summary to open it; a truncated file has neither. Its
records are still there in order up to the cut, though: schemas and channels first, then
chunks of messages. :class:`McapSalvage` walks them from the start and stops at the first
incomplete record, so every complete chunk comes back. It offers the few reader methods
:class:`~vinenav.io.bags.reader.BagFrames` uses (``connections``, ``messages``,
``deserialize``), so the replay runs on the salvaged part as on a whole file.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

MAGIC = b"\x89MCAP0\r\n"
_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = 0x03, 0x04, 0x05, 0x06


@dataclass(frozen=True)
class SalvagedConnection:
    id: int
    topic: str
    msgtype: str


def _string(data: bytes, at: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", data, at)
    return data[at + 4 : at + 4 + n].decode("utf-8"), at + 4 + n


def _records(data: bytes, at: int) -> Iterator[tuple[int, bytes]]:
    """``(opcode, body)`` of each complete record from ``at``; stops at the first cut one."""
    while at + 9 <= len(data):
        op = data[at]
        (n,) = struct.unpack_from("<Q", data, at + 1)
        if at + 9 + n > len(data):
            return
        yield op, data[at + 9 : at + 9 + n]
        at += 9 + n


class McapSalvage:
    """The complete records of a (truncated) mcap file, as a minimal rosbags-like reader."""

    def __init__(self, path: Path, typestore: Any) -> None:
        self.path = path
        self._ts = typestore
        data = path.read_bytes()
        if not data.startswith(MAGIC):
            raise ValueError(f"{path}: not an mcap file")
        schemas: dict[int, str] = {}
        channels: dict[int, SalvagedConnection] = {}
        self._messages: list[tuple[int, int, bytes]] = []  # channel id, log time ns, data
        self.chunks = 0

        def visit(op: int, body: bytes, nested: bool) -> None:
            if op == _SCHEMA:
                (sid,) = struct.unpack_from("<H", body, 0)
                schemas[sid], _ = _string(body, 2)
            elif op == _CHANNEL:
                cid, sid = struct.unpack_from("<HH", body, 0)
                topic, _ = _string(body, 4)
                channels[cid] = SalvagedConnection(cid, topic, schemas.get(sid, ""))
            elif op == _MESSAGE:
                cid, _seq, log_time, _pub = struct.unpack_from("<HIQQ", body, 0)
                self._messages.append((cid, log_time, body[22:]))
            elif op == _CHUNK and not nested:
                self._chunk(body, lambda o, b: visit(o, b, True))

        for op, body in _records(data, len(MAGIC)):
            visit(op, body, False)
        self.connections = [c for c in channels.values() if c.msgtype]
        self._by_id = {c.id: c for c in self.connections}
        self.message_count = len(self._messages)

    def _chunk(self, body: bytes, visit: Any) -> None:
        from rosbags.rosbag2.storage_mcap import decompress

        _start, _end, size, crc = struct.unpack_from("<QQQI", body, 0)
        compression, at = _string(body, 28)
        (n,) = struct.unpack_from("<Q", body, at)
        raw = decompress(body[at + 8 : at + 8 + n], compression, size, crc)
        self.chunks += 1
        for op, inner in _records(raw, 0):
            visit(op, inner)

    def __enter__(self) -> McapSalvage:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        return None

    def messages(
        self, connections: Sequence[SalvagedConnection] = ()
    ) -> Iterator[tuple[SalvagedConnection, int, bytes]]:
        wanted = {c.id for c in connections} if connections else set(self._by_id)
        for cid, t_ns, raw in sorted(self._messages, key=lambda m: m[1]):
            if cid in wanted:
                yield self._by_id[cid], t_ns, raw

    def deserialize(self, raw: bytes, msgtype: str) -> Any:
        return self._ts.deserialize_cdr(raw, msgtype)
