"""Text on the wire: NUL-terminated names and STATUSTEXT chunks.

MAVLink 2 STATUSTEXT carries 50 bytes; longer texts go as chunks with one non-zero ``id``
and ``chunk_seq`` 0, 1, ...; the last chunk is shorter than 50 bytes (an empty one follows a
text that fills its last chunk exactly).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

from .dialect import enum_name

STATUSTEXT_LEN = 50
_chunk_ids = itertools.count(1)


def c_string(raw) -> str:
    """A char[] field (param_id, name, text) as str, cut at the first NUL."""
    if isinstance(raw, (bytes, bytearray)):
        raw = bytes(raw).decode("utf-8", "replace")
    return str(raw).split("\x00", 1)[0]


def statustexts(mav, severity: int, text: str) -> list:
    """STATUSTEXT message(s) for a text: one plain message (id 0) up to 50 bytes, else chunks
    (at most 256)."""
    raw = text.encode("utf-8", "replace")
    if len(raw) <= STATUSTEXT_LEN:
        return [mav.statustext_encode(severity, raw, 0, 0)]
    msg_id = next(_chunk_ids) % 0xFFFF or next(_chunk_ids)
    parts = [raw[i:i + STATUSTEXT_LEN] for i in range(0, len(raw), STATUSTEXT_LEN)]
    if len(parts[-1]) == STATUSTEXT_LEN:
        parts.append(b"")
    return [mav.statustext_encode(severity, p, msg_id, k) for k, p in enumerate(parts[:256])]


def statustext(mav, severity: int, text: str):
    """One STATUSTEXT, cut to 50 bytes (use :func:`statustexts` for longer texts)."""
    return mav.statustext_encode(severity, text.encode("utf-8", "replace")[:STATUSTEXT_LEN], 0, 0)


@dataclass(frozen=True)
class StatusText:
    """A whole STATUSTEXT as received: arrival time (monotonic s), source, MAV_SEVERITY, text."""

    time: float
    sysid: int
    compid: int
    severity: int
    text: str

    @property
    def severity_name(self) -> str:
        return enum_name("MAV_SEVERITY", self.severity)


class StatusTextAssembler:
    """Whole STATUSTEXT messages from chunks; ``add`` returns the StatusText once complete."""

    MAX_TRAINS = 32   # abandoned chunk trains kept at most

    def __init__(self):
        self._parts: dict = {}

    def add(self, m, src: tuple[int, int], now: float) -> StatusText | None:
        text = c_string(m.text)
        msg_id = getattr(m, "id", 0) or 0
        if msg_id == 0:
            return StatusText(now, src[0], src[1], m.severity, text)
        key = (src, msg_id)
        parts = self._parts.setdefault(key, {})
        parts[getattr(m, "chunk_seq", 0)] = text
        if len(text) >= STATUSTEXT_LEN:
            if len(self._parts) > self.MAX_TRAINS:
                self._parts.pop(next(iter(self._parts)))
            return None
        del self._parts[key]
        return StatusText(now, src[0], src[1], m.severity, "".join(parts[i] for i in sorted(parts)))
