"""The plant's MAVLink parameter protocol on its SIM_* set: messages in, messages out.

PARAM_REQUEST_LIST -> every parameter as PARAM_VALUE (MAV_PARAM_TYPE_REAL32, count and
index set); PARAM_REQUEST_READ -> that one (by index, or by name when the index is -1; an
unknown one gets no answer); PARAM_SET -> the value in force as PARAM_VALUE, preceded by a
STATUSTEXT (WARNING, "plant: <why>") when the value is refused (read only, not finite, out of
range, not an integer: :meth:`sitl_plant.sim_params.SimParams.set`). A PARAM_SET of an
unknown name is counted as ``unhandled`` and not answered. No socket and no clock: the node
sends the answers to the requester.
"""

from __future__ import annotations

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.text import c_string, statustexts

PARAM_MESSAGES = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"})


class ParamProtocol:
    """``params``: the :class:`~sitl_plant.sim_params.SimParams`; ``mav``: a pymavlink
    encoder (used to build messages only); ``stats``: counters ``param_sets`` and
    ``unhandled`` are incremented there."""

    def __init__(self, params, mav, stats: dict):
        self.params = params
        self.mav = mav
        self.stats = stats

    def handle(self, m) -> tuple[list, str | None]:
        """A PARAM_* message -> (messages for its sender, a line for the node's log or None)."""
        mtype = m.get_type()
        params = self.params
        if mtype == "PARAM_REQUEST_LIST":
            return [self.value(i) for i in range(len(params))], None
        if mtype == "PARAM_REQUEST_READ":
            i = m.param_index if m.param_index >= 0 else params.index.get(c_string(m.param_id))
            return ([self.value(i)] if i is not None and 0 <= i < len(params) else []), None
        if mtype != "PARAM_SET":
            raise ValueError(f"not a parameter message: {mtype}")
        name = c_string(m.param_id)
        if name not in params.index:
            self.stats["unhandled"] += 1
            return [], None
        self.stats["param_sets"] += 1
        out, note = [], None
        try:
            note = f"{name} = {params.set(name, m.param_value):g}"
        except ValueError as e:
            out = statustexts(self.mav, mavlink2.MAV_SEVERITY_WARNING, f"plant: {e}")
        out.append(self.value(params.index[name]))
        return out, note

    def value(self, i: int):
        """PARAM_VALUE of parameter number ``i``."""
        s = self.params.specs[i]
        return self.mav.param_value_encode(s.name.encode(), self.params.get(s.name),
                                           mavlink2.MAV_PARAM_TYPE_REAL32, len(self.params), i)
