"""The binary logs the nodes write: float64 rows under a one-line self-describing header.

``autopilot run --log FILE`` (one row per control step) and ``sitl-plant run --state-log
FILE`` (one row per tick) write this format, so a reader needs no code of the writer::

    FTSITL-LOG 1 {"kind": "flight", "columns": ["t", ...]}<spaces>\\n   (a multiple of 8 bytes)
    row 0: len(columns) little-endian float64
    row 1: ...

A partly written last row (a killed process) is dropped by :func:`read_log`.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Sequence

import numpy as np

MAGIC = b"FTSITL-LOG 1 "


class LogFormatError(ValueError):
    """Not a log of this format (the message names the file)."""


def header(kind: str, columns: Sequence[str]) -> bytes:
    """The header line for a log of ``columns``, padded to a multiple of 8 bytes."""
    body = MAGIC + json.dumps({"kind": kind, "columns": list(columns)}).encode()
    pad = (-(len(body) + 1)) % 8
    return body + b" " * pad + b"\n"


def open_log(path, kind: str, columns: Sequence[str]) -> BinaryIO:
    """A new log file with its header written; write rows with ``f.write(row.tobytes())``."""
    f = open(path, "wb")
    f.write(header(kind, columns))
    return f


@dataclass(frozen=True)
class Log:
    kind: str
    columns: tuple[str, ...]
    rows: np.ndarray           # (n, len(columns)) float64

    def col(self, name: str) -> np.ndarray:
        return self.rows[:, self.columns.index(name)]

    @property
    def index(self) -> dict[str, int]:
        return {c: i for i, c in enumerate(self.columns)}


def read_log(path) -> Log:
    """The whole log (a partly written last row is dropped)."""
    data = Path(path).read_bytes()
    nl = data.find(b"\n")
    if not data.startswith(MAGIC) or nl < 0:
        raise LogFormatError(f"{path}: not an ftsitl log (no {MAGIC.decode().strip()!r} header)")
    try:
        meta = json.loads(data[len(MAGIC):nl])
        columns = tuple(str(c) for c in meta["columns"])
        kind = str(meta.get("kind", ""))
    except (ValueError, KeyError, TypeError) as e:
        raise LogFormatError(f"{path}: bad log header: {e}") from None
    width = 8 * len(columns)
    body = data[nl + 1:]
    n = len(body) // width if width else 0
    raw = np.frombuffer(body[: n * width], dtype="<f8")
    return Log(kind, columns, raw[: n * len(columns)].reshape(n, len(columns)).copy())
