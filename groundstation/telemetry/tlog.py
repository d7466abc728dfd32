"""Telemetry logs in the .tlog format of MAVProxy / QGC / pymavlink.

A .tlog has no header: it is a sequence of records, each an 8-byte big-endian
unsigned timestamp in microseconds since the Unix epoch followed by one raw MAVLink
packet (v1 or v2, signed or not) exactly as it was received. ``mavlogdump.py`` and
``pymavlink.mavutil.mavlink_connection(path)`` read it.

Timestamps are given by the caller (no clock is read here), so writing is
deterministic. The readers resynchronise after a damaged record (a flipped byte) on the next
valid one, as ``mavlogdump.py`` does, instead of stopping there. Note that mavutil's reader
exposes the two low bits of the stamp as ``msg._link`` (MAVProxy's multi-link convention);
plain stamps leave them as they are.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import BinaryIO, Iterator

from ftsitl.mavlink import mavlink2

STAMP = struct.Struct(">Q")
"""Record timestamp: uint64 big-endian, microseconds since 1970-01-01 UTC."""

MAGIC_V1 = 0xFE
MAGIC_V2 = 0xFD
_V1_OVERHEAD = 6 + 2  # header + CRC
_V2_OVERHEAD = 10 + 2  # header + CRC
_V2_SIGNATURE_LEN = 13
_V2_FLAG_SIGNED = 0x01
_UINT64_MAX = 2**64 - 1


class TlogError(ValueError):
    """A .tlog is malformed at byte ``offset`` (offset of the record's timestamp)."""

    def __init__(self, reason: str, offset: int) -> None:
        self.reason = reason
        self.offset = offset
        super().__init__(f"tlog offset {offset}: {reason}")


def frame_length(header: bytes | bytearray | memoryview) -> int:
    """Total length in bytes of the MAVLink frame whose first bytes are ``header``.

    Needs 2 bytes for v1 (magic, payload length) and 3 bytes for v2 (magic, payload
    length, incompat flags). Raises ValueError on a bad magic byte or if
    ``header`` is too short to tell.
    """
    if len(header) < 2:
        raise ValueError("need at least 2 bytes to size a MAVLink frame")
    magic, payload_len = header[0], header[1]
    if magic == MAGIC_V1:
        return _V1_OVERHEAD + payload_len
    if magic == MAGIC_V2:
        if len(header) < 3:
            raise ValueError("need 3 bytes to size a MAVLink 2 frame")
        signed = header[2] & _V2_FLAG_SIGNED
        return _V2_OVERHEAD + payload_len + (_V2_SIGNATURE_LEN if signed else 0)
    raise ValueError(f"bad MAVLink magic byte 0x{magic:02x}")


class TlogWriter:
    """Append records to a .tlog, flushing after each one.

    ``dest`` is a path (opened for writing, or appending with ``append=True``) or an
    already-open binary file (not closed by ``close`` unless we opened it).
    Use as a context manager or call ``close()``.
    """

    def __init__(self, dest: str | Path | BinaryIO, *, append: bool = False) -> None:
        if isinstance(dest, (str, Path)):
            self._file: BinaryIO = open(dest, "ab" if append else "wb")
            self._owned = True
        else:
            self._file = dest
            self._owned = False
        self.records = 0

    def write(self, t_us: int, packet: bytes | bytearray | memoryview) -> None:
        """Write one record: ``t_us`` (int microseconds since the Unix epoch) and
        exactly one raw MAVLink packet. Raises ValueError if ``packet`` is not a
        single complete MAVLink v1/v2 frame or ``t_us`` is not a uint64."""
        if isinstance(t_us, bool) or not isinstance(t_us, int) or not 0 <= t_us <= _UINT64_MAX:
            raise ValueError(f"t_us must be an int in [0, 2**64), got {t_us!r}")
        packet = bytes(packet)
        expected = frame_length(packet[:3])
        if len(packet) != expected:
            raise ValueError(f"packet is {len(packet)} bytes but its header says {expected}")
        self._file.write(STAMP.pack(t_us) + packet)
        self._file.flush()
        self.records += 1

    def write_message(self, t_us: int, msg: mavlink2.MAVLink_message) -> None:
        """Write a pymavlink message that has been packed or decoded (its buffer is used)."""
        buf = msg.get_msgbuf()
        if not buf:
            raise ValueError(f"{msg.get_type()} has no packed buffer; pack() it first")
        self.write(t_us, buf)

    def close(self) -> None:
        """Flush, and close the file if this writer opened it."""
        if self._file.closed:
            return
        self._file.flush()
        if self._owned:
            self._file.close()

    def __enter__(self) -> "TlogWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


RESYNC_STAMP_WINDOW_US = 86_400 * 10**6
"""While resynchronising, a candidate record's stamp must be within a day of the last good one."""


def frame_crc_ok(packet, dialect=mavlink2) -> bool | None:
    """Whether a whole MAVLink frame's CRC (with its message's CRC_EXTRA) is right; None when
    ``dialect`` does not know the message id (the CRC cannot be checked)."""
    v2 = packet[0] == MAGIC_V2
    msgid = (packet[7] | packet[8] << 8 | packet[9] << 16) if v2 else packet[5]
    cls = dialect.mavlink_map.get(msgid)
    if cls is None:
        return None
    sig = _V2_SIGNATURE_LEN if v2 and packet[2] & _V2_FLAG_SIGNED else 0
    end = len(packet) - 2 - sig
    crc = dialect.x25crc(bytes(packet[1:end]))
    crc.accumulate(bytes([cls.crc_extra]))
    return crc.crc == packet[end] | packet[end + 1] << 8


def _read_all(source) -> bytes:
    if isinstance(source, (str, Path)):
        with open(source, "rb") as f:
            return f.read()
    return source.read()


def _record_at(data: bytes, pos: int):
    """(t_us, packet) of the record at ``pos``, or the reason it is not one ("truncated", or
    what is wrong with the frame header)."""
    n = len(data)
    if pos + STAMP.size + 2 > n:
        return "truncated"
    head = data[pos + STAMP.size: pos + STAMP.size + 3]
    try:
        total = frame_length(head)
    except ValueError as err:
        return "truncated" if len(head) < 3 and head[:1] == bytes([MAGIC_V2]) else str(err)
    end = pos + STAMP.size + total
    if end > n:
        return "truncated"
    (t_us,) = STAMP.unpack_from(data, pos)
    return t_us, data[pos + STAMP.size: end]


def _scan(data: bytes, accept, allow_truncated_tail: bool, resync: bool, skipped):
    """Yield (offset, t_us, packet, accepted) for each good record of ``data``. ``accept(packet)``
    gives the record's value or None for a corrupt frame. With ``resync`` a bad record is
    skipped: the scan goes on at the next offset where a record with a plausible stamp, a
    frame the dialect knows with a right CRC, and an accepted value begins (``skipped`` gets
    the (offset, reason) of what was jumped over); without, TlogError. A file without one
    valid record is no tlog: TlogError either way."""
    pos, n, last_t = 0, len(data), None
    while pos < n:
        rec = _record_at(data, pos)
        value = None
        if not isinstance(rec, str):
            value = accept(rec[1])
            if value is None:
                rec = "cannot decode packet (bad CRC or payload)"
        if not isinstance(rec, str):
            t_us, packet = rec
            yield pos, t_us, packet, value
            last_t = t_us
            pos += STAMP.size + len(packet)
            continue
        nxt = _next_record(data, pos + 1, last_t, accept) if resync else None
        if nxt is None:
            if rec == "truncated" and allow_truncated_tail:
                return
            if rec == "truncated" or not resync:
                raise TlogError(rec if rec != "truncated" else "truncated record", pos)
            if last_t is None:                    # not one valid record: not a tlog at all
                raise TlogError(f"{rec}; no valid record in the file", pos)
            if skipped is not None:
                skipped.append((pos, f"{rec}; nothing valid after it"))
            return
        if skipped is not None:
            skipped.append((pos, rec))
        pos = nxt


def _next_record(data: bytes, start: int, last_t, accept) -> int | None:
    n = len(data)
    for p in range(start, n - STAMP.size - 2):
        if data[p + STAMP.size] not in (MAGIC_V1, MAGIC_V2):
            continue
        rec = _record_at(data, p)
        if isinstance(rec, str):
            continue
        t_us, packet = rec
        if last_t is not None and abs(t_us - last_t) > RESYNC_STAMP_WINDOW_US:
            continue
        if frame_crc_ok(packet) and accept(packet) is not None:
            return p
    return None


def iter_records(source: str | Path | BinaryIO, *, allow_truncated_tail: bool = True, resync: bool = True,
                 skipped: list | None = None) -> Iterator[tuple[int, bytes]]:
    """Yield ``(t_us, packet_bytes)`` for each record of a .tlog.

    A record cut short at the end of the file (a writer stopped mid-record) is dropped
    silently when ``allow_truncated_tail`` (else TlogError). A damaged record (a bad magic
    byte, a wrong CRC of a message the common dialect knows) is skipped and reading goes on
    at the next valid record (``resync``, as mavlogdump does; ``skipped`` collects
    (offset, reason)); with ``resync=False`` it raises TlogError.
    """
    def accept(packet):
        return packet if frame_crc_ok(packet) is not False else None
    for _, t_us, packet, _ in _scan(_read_all(source), accept, allow_truncated_tail, resync, skipped):
        yield t_us, packet


def read_tlog(
    source: str | Path | BinaryIO,
    *,
    dialect=mavlink2,
    allow_truncated_tail: bool = True,
    resync: bool = True,
    skipped: list | None = None,
) -> Iterator[tuple[int, mavlink2.MAVLink_message]]:
    """Yield ``(t_us, message)`` for each record, decoded with pymavlink's parser.

    Messages unknown to ``dialect`` come back as ``MAVLink_unknown`` (type
    ``UNKNOWN_<id>``). Signatures are not verified. A record that does not decode (bad
    CRC, bad header) is skipped and reading resynchronises on the next valid record
    (``skipped`` collects (offset, reason)); with ``resync=False`` it raises TlogError.
    """
    mav = dialect.MAVLink(None)

    def accept(packet):
        try:
            return mav.decode(bytearray(packet))
        except (dialect.MAVError, struct.error, IndexError, ValueError):
            return None
    for _, t_us, _, msg in _scan(_read_all(source), accept, allow_truncated_tail, resync, skipped):
        msg._timestamp = t_us * 1e-6  # as mavutil's log reader sets it
        yield t_us, msg
