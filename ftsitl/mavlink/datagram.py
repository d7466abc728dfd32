"""Whole UDP datagrams in and out (every node's receive path and its send sequence).

pymavlink's ``parse_buffer`` of a whole datagram costs 7-12 us, byte-at-a-time
``parse_char`` 80-240 us (``../shared/mavlink/CONVENTIONS.md``): feed whole datagrams.
"""
from __future__ import annotations

from .dialect import mavlink2

DROP_COUNTERS = ("bad_datagrams", "truncated", "bad_frames")
"""The keys :func:`parse_datagram` increments in its ``stats`` dict."""


def new_parser(src_system: int = 0, src_component: int = 0) -> mavlink2.MAVLink:
    """A receiving parser that skips garbage instead of raising on it."""
    p = mavlink2.MAVLink(None, srcSystem=src_system, srcComponent=src_component)
    p.robust_parsing = True
    return p


def parse_datagram(parser, data: bytes, stats: dict) -> list:
    """Decode one whole datagram; bad frames are counted in ``stats`` and dropped.

    Returns the good messages. A partial frame left at the end is discarded so it cannot
    join the next datagram (UDP datagrams are self-contained). ``stats`` must hold the
    :data:`DROP_COUNTERS`."""
    try:
        msgs = parser.parse_buffer(data) or []
    except Exception:   # pymavlink raises MAVError, struct.error, IndexError on garbage
        msgs = []
        stats["bad_datagrams"] += 1
    if parser.buf_len():
        stats["truncated"] += 1
        parser.buf = bytearray()
        parser.buf_index = 0
        parser.expected_length = mavlink2.HEADER_LEN_V1 + 2
    return _good(msgs, stats)


def parse_stream(parser, data: bytes, stats: dict) -> list:
    """Decode the next bytes of a byte stream (TCP): as :func:`parse_datagram`, but a frame cut
    at the end stays in ``parser`` to be completed by the next bytes."""
    try:
        msgs = parser.parse_buffer(data) or []
    except Exception:   # pymavlink raises MAVError, struct.error, IndexError on garbage
        msgs = []
        stats["bad_datagrams"] += 1
    return _good(msgs, stats)


def _good(msgs: list, stats: dict) -> list:
    good = []
    for m in msgs:
        if m.get_type() == "BAD_DATA":
            stats["bad_frames"] += 1
        else:
            good.append(m)
    return good


def holds_message(data: bytes, msg_ids) -> bool:
    """Whether the datagram ``data`` holds a frame of one of ``msg_ids`` (message ids), read from
    the frames' headers alone (no checksum, no decoding: 0.4 us a frame here, against 20 us and
    more for pymavlink to decode a message). Bytes that do not frame as MAVLink 1 or 2 count as
    holding one, so that whatever is odd still reaches the parser and its drop counters."""
    pos, n = 0, len(data)
    while pos < n:
        stx = data[pos]
        if stx == mavlink2.PROTOCOL_MARKER_V2 and pos + 10 <= n:
            msgid = data[pos + 7] | (data[pos + 8] << 8) | (data[pos + 9] << 16)
            size = 12 + data[pos + 1] + (13 if data[pos + 2] & mavlink2.MAVLINK_IFLAG_SIGNED else 0)
        elif stx == mavlink2.PROTOCOL_MARKER_V1 and pos + 6 <= n:
            msgid, size = data[pos + 5], 8 + data[pos + 1]
        else:
            return True
        if msgid in msg_ids:
            return True
        pos += size
    return False


def pack_next(msg, mav) -> bytes:
    """Pack ``msg`` with ``mav``'s identity and sequence, then advance that sequence
    (one sequence per link, as PX4 keeps one per channel)."""
    buf = msg.pack(mav)
    mav.seq = (mav.seq + 1) & 0xFF
    return buf
