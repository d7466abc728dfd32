"""Vehicle side of the MAVLink parameter protocol for :class:`autopilot.params.ParamStore`:
a state machine without sockets or clock.

PARAM_REQUEST_LIST -> every PARAM_VALUE (count, index); PARAM_REQUEST_READ by name
(index -1) or index -> PARAM_VALUE; PARAM_SET -> the value in force as PARAM_VALUE (also
when refused, with a STATUSTEXT saying why). Unknown names get no answer.

Encoding as PX4 (MAV_AUTOPILOT_PX4): REAL32 values travel as floats; INT32 values
bytewise, the int's four bytes in the float field (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE).
"""

from __future__ import annotations

from typing import Callable

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.params import INT_PARAM_TYPES, param_decode, param_encode
from ftsitl.mavlink.text import c_string as param_name
from ftsitl.mavlink.text import statustexts

from ..params import INT, ParamError


def encode_value(spec, value: float) -> tuple[float, int]:
    """(float for PARAM_VALUE.param_value, MAV_PARAM_TYPE) of a parameter value."""
    if spec.type == INT:
        return param_encode(int(value), mavlink2.MAV_PARAM_TYPE_INT32), mavlink2.MAV_PARAM_TYPE_INT32
    return float(value), mavlink2.MAV_PARAM_TYPE_REAL32


def decode_value(spec, wire_value: float, wire_type: int) -> float:
    """The number a PARAM_SET means (bytewise for the integer types, as PX4 does)."""
    if spec.type == INT and wire_type in INT_PARAM_TYPES:
        return float(param_decode(wire_value, wire_type))
    return float(wire_value)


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
