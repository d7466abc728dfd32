"""Where the vehicle may be sent and may fly: one set of position limits and PX4's simple
geofence, pure (values in, values out).

Positions are the paper's local frame: x, y horizontal and z up, metres from home; the
ground is z = 0 (home level).

:class:`PositionLimits` is the one check every position target passes, wherever it comes
from (COMMAND_LONG / COMMAND_INT targets, SET_POSITION_TARGET_LOCAL_NED setpoints, mission
items at upload):

* finite x, y, z;
* height 0 <= z <= the highest allowed: MIS_ALT_MAX, or GF_MAX_VER_DIST when that is set
  and lower (a target under the ground would fly the vehicle into it);
* horizontal distance from home sqrt(x^2 + y^2) <= GF_MAX_HOR_DIST when that is set.

Global coordinates are checked before they are converted (|lat| <= 90 deg, |lon| <= 180 deg:
:func:`global_position_error`).

:class:`Geofence` watches the flight (PX4's GF_MAX_HOR_DIST / GF_MAX_VER_DIST / GF_ACTION;
0 = that limit off, both off = no fence): leaving the fenced cylinder while flying is a
breach, reported once per breach with the GF_ACTION to take (0 none, 1 warning, 2 hold,
3 return, 4 terminate, 5 land); coming back inside re-arms it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

GF_NONE, GF_WARN, GF_HOLD, GF_RETURN, GF_TERMINATE, GF_LAND = range(6)
ACTION_NAMES = {GF_NONE: "none", GF_WARN: "warning", GF_HOLD: "hold", GF_RETURN: "return",
                GF_TERMINATE: "terminate", GF_LAND: "land"}
GROUND_Z = 0.0
"""The lowest target height (m above home)."""


@dataclass(frozen=True)
class PositionLimits:
    """``alt_max``: m above home (MIS_ALT_MAX); ``fence_hor`` / ``fence_ver``: GF_MAX_HOR_DIST /
    GF_MAX_VER_DIST, m (0 = off)."""

    alt_max: float = 100.0
    fence_hor: float = 0.0
    fence_ver: float = 0.0

    @classmethod
    def from_params(cls, get) -> "PositionLimits":
        """From a parameter getter (``ParamStore.get``)."""
        return cls(get("MIS_ALT_MAX"), get("GF_MAX_HOR_DIST"), get("GF_MAX_VER_DIST"))

    @property
    def top(self) -> float:
        """The highest allowed target, m above home."""
        return min(self.alt_max, self.fence_ver) if self.fence_ver > 0 else self.alt_max

    def check(self, x: float, y: float, z: float) -> str | None:
        """Why the local target (x, y, z) is refused, or None when it is allowed."""
        if not all(math.isfinite(v) for v in (x, y, z)):
            return "position is not finite"
        if z < GROUND_Z:
            return f"height {z:.1f} m is under the ground (home level)"
        if z > self.top:
            return f"height {z:.1f} m above home is over the {self.top:g} m limit"
        if self.fence_hor > 0 and math.hypot(x, y) > self.fence_hor:
            return f"{math.hypot(x, y):.1f} m from home is beyond the {self.fence_hor:g} m geofence"
        return None


def global_position_error(lat: float, lon: float) -> str | None:
    """Why a latitude / longitude (deg) is not a place, or None."""
    if not (math.isfinite(lat) and -90.0 <= lat <= 90.0):
        return f"latitude {lat:g} deg is not in [-90, 90]"
    if not (math.isfinite(lon) and -180.0 <= lon <= 180.0):
        return f"longitude {lon:g} deg is not in [-180, 180]"
    return None


@dataclass(frozen=True)
class FenceBreach:
    """The vehicle left the fence: ``action`` (GF_ACTION) and the ``text`` saying where."""

    action: int
    text: str


class Geofence:
    """PX4's cylinder about home: ``hor_max`` (GF_MAX_HOR_DIST, m), ``ver_max``
    (GF_MAX_VER_DIST, m above home), ``action`` (GF_ACTION); a limit of 0 is off."""

    def __init__(self, hor_max: float = 0.0, ver_max: float = 0.0, action: int = GF_HOLD):
        self.configure(hor_max, ver_max, action)
        self.breached = False

    def configure(self, hor_max: float, ver_max: float, action: int) -> None:
        self.hor_max = float(hor_max)
        self.ver_max = float(ver_max)
        self.action = int(action)

    @property
    def enabled(self) -> bool:
        return self.hor_max > 0 or self.ver_max > 0

    def outside(self, pos) -> str | None:
        """Why ``pos`` (local x, y, z) is outside the fence, or None."""
        d = math.hypot(pos[0], pos[1])
        if self.hor_max > 0 and d > self.hor_max:
            return f"{d:.1f} m from home, beyond {self.hor_max:g} m"
        if self.ver_max > 0 and pos[2] > self.ver_max:
            return f"{pos[2]:.1f} m above home, over {self.ver_max:g} m"
        return None

    def check(self, pos, flying: bool) -> FenceBreach | None:
        """The breach when ``pos`` has just left the fence while ``flying`` (once per breach);
        None otherwise (also with the fence off)."""
        if not self.enabled:
            return None
        why = self.outside(pos)
        if why is None:
            self.breached = False
            return None
        if self.breached or not flying:
            return None
        self.breached = True
        return FenceBreach(self.action, f"Geofence breached: {why}; GF_ACTION {self.action} "
                                        f"({ACTION_NAMES.get(self.action, '?')})")


__all__ = ["PositionLimits", "Geofence", "FenceBreach", "global_position_error", "ACTION_NAMES",
           "GF_NONE", "GF_WARN", "GF_HOLD", "GF_RETURN", "GF_TERMINATE", "GF_LAND"]
