"""MAVLink's X.25 CRC (CRC-16/MCRF4XX) and MAVLink 2 framing as numba kernels, for the four
datagram kernels that bypass pymavlink on the 500 Hz simulator link: the sensor datagram's
packer (``sitl_plant.wire.pack_sensor_datagram``) and unpacker
(``autopilot.wire.unpack_sensor_datagram``), the answer's packer
(``autopilot.wire.pack_actuator_datagram``) and unpacker
(``sitl_plant.wire.unpack_actuator_datagram``). Everything else goes through pymavlink.
pymavlink's pack and parse of one HIL_ACTUATOR_CONTROLS cost 12 and 20 us hot, 70 us each in
the paced loop (cold caches): more than the autopilot's whole control step.

A frame's checksum: ``x25_byte(x25(frame, 1, end, 0xFFFF), crc_extra)`` over the bytes after
the start marker up to the end of the payload, then the message's CRC_EXTRA (MAVLink spec,
"CRC_EXTRA calculation"); sent little-endian.
"""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def x25_byte(crc, byte):
    """``crc`` (16 bits) with one more byte accumulated."""
    tmp = (byte ^ (crc & 0xFF)) & 0xFF
    tmp = (tmp ^ (tmp << 4)) & 0xFF
    return ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF


@numba.njit(cache=True)
def x25(buf, start, stop, crc):
    """``crc`` with the bytes ``buf[start:stop]`` accumulated."""
    for i in range(start, stop):
        crc = x25_byte(crc, buf[i])
    return crc


STX_V2 = 0xFD
"""MAVLink 2's start marker."""
HEADER_LEN_V2 = 10
"""MAVLink 2 header bytes (start marker included) before the payload; 2 checksum bytes follow it."""


@numba.njit(cache=True)
def frame_v2(out, pos, payload, plen, seq, sysid, compid, msgid, crc_extra):
    """Write one unsigned MAVLink 2 frame of ``payload[:plen]`` at ``out[pos:]``, with MAVLink 2's
    trailing-zero truncation of the payload (at least one byte kept), byte for byte as
    pymavlink's ``pack``. Returns the end position."""
    while plen > 1 and payload[plen - 1] == 0:
        plen -= 1
    out[pos] = STX_V2
    out[pos + 1] = plen
    out[pos + 2] = 0
    out[pos + 3] = 0
    out[pos + 4] = seq & 0xFF
    out[pos + 5] = sysid
    out[pos + 6] = compid
    out[pos + 7] = msgid & 0xFF
    out[pos + 8] = (msgid >> 8) & 0xFF
    out[pos + 9] = (msgid >> 16) & 0xFF
    for i in range(plen):
        out[pos + 10 + i] = payload[i]
    end = pos + 10 + plen
    crc = x25_byte(x25(out, pos + 1, end, 0xFFFF), crc_extra)
    out[end] = crc & 0xFF
    out[end + 1] = crc >> 8
    return end + 2


@numba.njit(cache=True)
def read_frame_v2(buf, pos, n, msgid, crc_extra, full_len, payload):
    """The unsigned MAVLink 2 frame at ``buf[pos:n]`` if it is message ``msgid`` with a good
    checksum and a payload of at most ``full_len`` bytes: its payload, zero-extended to
    ``full_len`` (the trailing zeros MAVLink 2 truncates restored), is written to ``payload``
    and the frame's end position returned; -1 otherwise (a signed frame or one with other
    incompatibility flags, another message, a short buffer, a bad checksum). The sender's
    system and component are ``buf[pos + 5]`` and ``buf[pos + 6]``."""
    if pos + HEADER_LEN_V2 + 2 > n or buf[pos] != STX_V2 or buf[pos + 2] != 0:
        return -1
    plen = np.int64(buf[pos + 1])
    end = pos + HEADER_LEN_V2 + plen
    if end + 2 > n or plen > full_len:
        return -1
    got = np.int64(buf[pos + 7]) | (np.int64(buf[pos + 8]) << 8) | (np.int64(buf[pos + 9]) << 16)
    if got != msgid:
        return -1
    crc = x25_byte(x25(buf, pos + 1, end, 0xFFFF), crc_extra)
    if buf[end] != (crc & 0xFF) or buf[end + 1] != (crc >> 8):
        return -1
    for i in range(plen):
        payload[i] = buf[pos + HEADER_LEN_V2 + i]
    for i in range(plen, full_len):
        payload[i] = 0
    return end + 2
