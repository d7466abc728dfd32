"""The plant's SIM_* parameters, asked of the autopilot's own component: a state machine
without sockets or clock (``now`` is passed in, wall seconds).

The simulator's parameters belong to the plant component (25, ``sitl_plant/sim_params.py``),
but a ground station's parameter module usually addresses the autopilot only: MAVProxy's
targets (sysid, 1) and files what comes from component 25 under another table. In PX4 SITL the
SIM_* parameters are the autopilot's own. So a PARAM_REQUEST_READ by name or a PARAM_SET of a
SIM_* name that is not one of the autopilot's, addressed to this autopilot, is passed on to the
plant (:meth:`SimParamProxy.request`, re-addressed to (sysid, 25); the node applies the same
gate as to a message sent to the plant directly: failure parameters only with
SYS_FAILURE_EN = 1), and the plant's PARAM_VALUE is answered to the requester once more as
from this component (:meth:`SimParamProxy.answer`), with index 65535 (not one of the
autopilot's indices, which MAVProxy accepts as "unknown index") and the autopilot's count.
So ``param fetch SIM_WIND_FX`` then ``param set SIM_WIND_FX 1.5`` work in stock MAVProxy.
PARAM_REQUEST_LIST stays the autopilot's own list (its count and indices are the autopilot's).
"""
from __future__ import annotations

from ftsitl.mavlink.text import c_string

SIM_PREFIX = "SIM_"
PENDING_S = 3.0
"""A request not answered by the plant within this long (wall s) is forgotten."""
MAX_PENDING = 64
UNKNOWN_INDEX = 65535


class SimParamProxy:
    """``mav``: the autopilot's encoder; ``own``: its parameter names (never passed on)."""

    def __init__(self, mav, sysid: int, plant_compid: int, own):
        self.mav = mav
        self.sysid = int(sysid)
        self.plant_compid = int(plant_compid)
        self.own = own
        self._pending: list[tuple[str, object, float]] = []    # (name, requester, deadline)

    def wants(self, m) -> str | None:
        """The SIM_* name ``m`` asks about when it is for the plant (see the module), else None."""
        t = m.get_type()
        if t == "PARAM_REQUEST_READ" and m.param_index >= 0 and m.param_index != UNKNOWN_INDEX:
            return None
        if t not in ("PARAM_SET", "PARAM_REQUEST_READ"):
            return None
        name = c_string(m.param_id)
        if not name.upper().startswith(SIM_PREFIX) or name in self.own:
            return None
        return name

    def request(self, m, requester, now: float):
        """The message for the plant of a request :meth:`wants` took; its answer will go to
        ``requester`` (an opaque value given back by :meth:`answer`)."""
        name = c_string(m.param_id)
        self.expect(name, requester, now)
        if m.get_type() == "PARAM_SET":
            return self.mav.param_set_encode(self.sysid, self.plant_compid, name.encode(), m.param_value,
                                             m.param_type)
        return self.mav.param_request_read_encode(self.sysid, self.plant_compid, name.encode(), -1)

    def expect(self, name: str, requester, now: float) -> None:
        """The plant's next PARAM_VALUE of ``name`` is answered to ``requester`` too."""
        self._pending = [p for p in self._pending if p[2] >= now][-(MAX_PENDING - 1):]
        self._pending.append((name, requester, now + PENDING_S))

    def answer(self, pv, count: int, now: float) -> list[tuple[object, object]]:
        """(requester, PARAM_VALUE from this component) for each request waiting for the
        plant's PARAM_VALUE ``pv``."""
        name = c_string(pv.param_id)
        out, keep = [], []
        for p in self._pending:
            if p[0] == name and p[2] >= now:
                out.append((p[1], self.mav.param_value_encode(name.encode(), pv.param_value, pv.param_type,
                                                              int(count), UNKNOWN_INDEX)))
            elif p[2] >= now:
                keep.append(p)
        self._pending = keep
        return out


__all__ = ["PENDING_S", "SIM_PREFIX", "SimParamProxy", "UNKNOWN_INDEX"]
