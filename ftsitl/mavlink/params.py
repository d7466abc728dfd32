"""Parameter values on the wire: PX4's bytewise encoding of integers.

PARAM_VALUE / PARAM_SET carry a float32. PX4 (and MAV_AUTOPILOT_GENERIC) put an integer
parameter's little-endian bytes into that float (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE);
ArduPilot casts the integer to float instead.
"""
from __future__ import annotations

import math
import struct

from .dialect import mavlink2

INT_PARAM_TYPES = {
    mavlink2.MAV_PARAM_TYPE_UINT8: "<B", mavlink2.MAV_PARAM_TYPE_INT8: "<b",
    mavlink2.MAV_PARAM_TYPE_UINT16: "<H", mavlink2.MAV_PARAM_TYPE_INT16: "<h",
    mavlink2.MAV_PARAM_TYPE_UINT32: "<I", mavlink2.MAV_PARAM_TYPE_INT32: "<i",
}
"""MAV_PARAM_TYPE of the integer types -> struct format of their bytes."""

PARAM_ID_LEN = 16


def uses_bytewise(autopilot: int | None) -> bool:
    """Whether a component encodes integer params bytewise (PX4, generic) rather than by
    casting to float (ArduPilot). Unknown components: bytewise, as PX4."""
    return autopilot != mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA


def param_encode(value: float, param_type: int, bytewise: bool = True) -> float:
    """The float for PARAM_SET / PARAM_VALUE.param_value that means ``value`` of ``param_type``.

    Integer types, bytewise: the integer's little-endian bytes (zero-extended to 4) read as
    a float32; by cast: the float of the integer. Raises ValueError for a non-integral or
    out-of-range integer, and for NaN/inf in an integer type.
    """
    fmt = INT_PARAM_TYPES.get(param_type)
    if fmt is None:
        return float(value)
    if not math.isfinite(value) or value != int(value):
        raise ValueError(f"{value!r} is not an integer")
    iv = int(value)
    try:
        raw = struct.pack(fmt, iv)
    except struct.error:
        raise ValueError(f"{iv} is out of range for {fmt[1:]}-type parameters") from None
    if not bytewise:
        return float(iv)
    return struct.unpack("<f", raw.ljust(4, b"\0"))[0]


def param_decode(wire_value: float, param_type: int, bytewise: bool = True) -> float | int:
    """Inverse of :func:`param_encode`: PARAM_VALUE.param_value -> the number."""
    fmt = INT_PARAM_TYPES.get(param_type)
    if fmt is None:
        return float(wire_value)
    if not bytewise:
        return int(round(wire_value)) if math.isfinite(wire_value) else 0
    raw = struct.pack("<f", wire_value)
    size = struct.calcsize(fmt)
    return struct.unpack(fmt, raw[:size])[0]
