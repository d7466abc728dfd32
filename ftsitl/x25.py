"""MAVLink's X.25 CRC (CRC-16/MCRF4XX) as numba kernels, for the two sensor-datagram kernels
that bypass pymavlink on the 500 Hz simulator link: the plant's packer
(``sitl_plant.wire.pack_sensor_datagram``) and the autopilot's unpacker
(``autopilot.wire.unpack_sensor_datagram``). Everything else goes through pymavlink.

A frame's checksum: ``x25_byte(x25(frame, 1, end, 0xFFFF), crc_extra)`` over the bytes after
the start marker up to the end of the payload, then the message's CRC_EXTRA (MAVLink spec,
"CRC_EXTRA calculation"); sent little-endian.
"""
from __future__ import annotations

import numba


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
