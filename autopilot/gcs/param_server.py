"""Vehicle side of the MAVLink parameter protocol for :class:`autopilot.params.ParamStore`:
a state machine without sockets or clock.

PARAM_REQUEST_LIST -> every PARAM_VALUE (count, index); PARAM_REQUEST_READ by name
(index -1) or index -> PARAM_VALUE; PARAM_SET -> the value in force as PARAM_VALUE (also
when refused, with a STATUSTEXT saying why). Unknown names get no answer.

Encoding as PX4 (MAV_AUTOPILOT_PX4): REAL32 values travel as floats; INT32 values
bytewise, the int's four bytes in the float field (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE).
"""

from __future__ import annotations

import os
import struct
from typing import Callable

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from ..params import INT, ParamError  # noqa: E402
from .telemetry import statustexts  # noqa: E402


def encode_value(spec, value: float) -> tuple[float, int]:
    """(float for PARAM_VALUE.param_value, MAV_PARAM_TYPE) of a parameter value."""
    if spec.type == INT:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0], mavlink2.MAV_PARAM_TYPE_INT32
    return float(value), mavlink2.MAV_PARAM_TYPE_REAL32


def decode_value(spec, wire_value: float, wire_type: int) -> float:
    """The number a PARAM_SET means (bytewise for INT32 as PX4 does)."""
    if spec.type == INT and wire_type in (mavlink2.MAV_PARAM_TYPE_INT32, mavlink2.MAV_PARAM_TYPE_UINT32,
                                          mavlink2.MAV_PARAM_TYPE_INT16, mavlink2.MAV_PARAM_TYPE_UINT16,
                                          mavlink2.MAV_PARAM_TYPE_INT8, mavlink2.MAV_PARAM_TYPE_UINT8):
        return float(struct.unpack("<i", struct.pack("<f", wire_value))[0])
    return float(wire_value)


def param_name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\x00", 1)[0]


class ParamServer:
    """``store``: the ParamStore; ``on_change(name, value)`` is called after a successful set."""

    def __init__(self, mav, store, on_change: Callable[[str, float], None] | None = None):
        self.mav = mav
        self.store = store
        self.on_change = on_change

    def handle(self, msg) -> list:
        """Messages to send back to the requester for one PARAM_* message."""
        t = msg.get_type()
        if t == "PARAM_REQUEST_LIST":
            return [self._value(i) for i in range(len(self.store))]
        if t == "PARAM_REQUEST_READ":
            if msg.param_index >= 0:
                return [self._value(msg.param_index)] if msg.param_index < len(self.store) else []
            i = self.store.index.get(param_name(msg.param_id))
            return [] if i is None else [self._value(i)]
        if t == "PARAM_SET":
            name = param_name(msg.param_id)
            i = self.store.index.get(name)
            if i is None:
                return []
            spec = self.store.specs[i]
            out = []
            try:
                v = self.store.set(name, decode_value(spec, msg.param_value, msg.param_type))
                if self.on_change:
                    self.on_change(name, v)
            except ParamError as e:
                out.extend(statustexts(self.mav, mavlink2.MAV_SEVERITY_WARNING, str(e)))
            out.insert(0, self._value(i))
            return out
        return []

    def _value(self, i: int):
        spec = self.store.specs[i]
        v, typ = encode_value(spec, self.store.get(spec.name))
        return self.mav.param_value_encode(spec.name.encode(), v, typ, len(self.store), i)
