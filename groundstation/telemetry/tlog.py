"""Telemetry logs in the .tlog format of MAVProxy / QGC / pymavlink.

A .tlog has no header: it is a sequence of records, each an 8-byte big-endian
unsigned timestamp in microseconds since the Unix epoch followed by one raw MAVLink
packet (v1 or v2, signed or not) exactly as it was received. ``mavlogdump.py`` and
``pymavlink.mavutil.mavlink_connection(path)`` read it.

Timestamps are given by the caller (no clock is read here), so writing is
deterministic. Note that mavutil's reader exposes the two low bits of the stamp as
``msg._link`` (MAVProxy's multi-link convention); plain stamps leave them as they are.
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


def iter_records(source: str | Path | BinaryIO, *, allow_truncated_tail: bool = True) -> Iterator[tuple[int, bytes]]:
    """Yield ``(t_us, packet_bytes)`` for each record of a .tlog.

    A record cut short at the end of the file (a writer stopped mid-record) is dropped
    silently when ``allow_truncated_tail`` (else TlogError). A bad magic byte raises
    TlogError: this reader does not resynchronise.
    """
    if isinstance(source, (str, Path)):
        with open(source, "rb") as f:
            yield from _iter_file(f, allow_truncated_tail)
    else:
        yield from _iter_file(source, allow_truncated_tail)


def _iter_file(f: BinaryIO, allow_truncated_tail: bool) -> Iterator[tuple[int, bytes]]:
    offset = 0
    while True:
        stamp = f.read(STAMP.size)
        if not stamp:
            return
        head = f.read(3) if len(stamp) == STAMP.size else b""
        if len(stamp) < STAMP.size or len(head) < 2:
            if allow_truncated_tail:
                return
            raise TlogError("truncated record", offset)
        try:
            total = frame_length(head)
        except ValueError as err:
            if len(head) < 3 and allow_truncated_tail:
                return
            raise TlogError(str(err), offset) from None
        packet = head + f.read(total - len(head))  # every frame is >= 8 bytes long
        if len(packet) < total:
            if allow_truncated_tail:
                return
            raise TlogError("truncated record", offset)
        (t_us,) = STAMP.unpack(stamp)
        yield t_us, packet
        offset += STAMP.size + total


def read_tlog(
    source: str | Path | BinaryIO,
    *,
    dialect=mavlink2,
    allow_truncated_tail: bool = True,
) -> Iterator[tuple[int, mavlink2.MAVLink_message]]:
    """Yield ``(t_us, message)`` for each record, decoded with pymavlink's parser.

    Messages unknown to ``dialect`` come back as ``MAVLink_unknown`` (type
    ``UNKNOWN_<id>``). Signatures are not verified. A CRC failure raises TlogError.
    """
    mav = dialect.MAVLink(None)
    offset = 0
    for t_us, packet in iter_records(source, allow_truncated_tail=allow_truncated_tail):
        try:
            msg = mav.decode(bytearray(packet))
        except dialect.MAVError as err:
            raise TlogError(f"cannot decode packet: {err}", offset) from None
        msg._timestamp = t_us * 1e-6  # as mavutil's log reader sets it
        yield t_us, msg
        offset += STAMP.size + len(packet)
