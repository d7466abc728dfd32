"""Mission items in MAVLink terms, and their MISSION_ITEM_INT encoding: one model for the
vehicle (``autopilot/gcs/mission_server.py`` stores these) and the ground station (plans,
files, the upload client).

Position encoding of ``MissionItem.x`` / ``MissionItem.y`` depends on the frame
(the MAVLink mission protocol convention for MISSION_ITEM_INT):

* global frames (``MAV_FRAME_GLOBAL*``, with or without ``_INT``): ``x`` latitude and
  ``y`` longitude as integers in degrees * 1e7 (degE7); ``z`` altitude in metres
  (AMSL, relative to home or above terrain, according to the frame).
* local frames (``MAV_FRAME_LOCAL_*`` / ``MAV_FRAME_BODY_*``): ``x``, ``y``, ``z`` in
  metres (floats); on the wire x and y are sent as metres * 1e4 in the int32 fields.
* ``MAV_FRAME_MISSION`` and anything else: ``x`` / ``y`` are param5 / param6 as-is
  (integers on the wire).

As in pymavlink, the non-INT global frames (e.g. ``MAV_FRAME_GLOBAL_RELATIVE_ALT``) are
still carried as degE7 in MISSION_ITEM_INT (what MAVSDK, QGC and PX4 do).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .dialect import mavlink2

GLOBAL_FRAMES: frozenset[int] = frozenset(
    {
        mavlink2.MAV_FRAME_GLOBAL,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink2.MAV_FRAME_GLOBAL_INT,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT,
        mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)
"""Frames whose x/y are latitude/longitude (stored as degE7 integers)."""

LOCAL_FRAMES: frozenset[int] = frozenset(
    {
        mavlink2.MAV_FRAME_LOCAL_NED,
        mavlink2.MAV_FRAME_LOCAL_ENU,
        mavlink2.MAV_FRAME_LOCAL_OFFSET_NED,
        mavlink2.MAV_FRAME_BODY_NED,
        mavlink2.MAV_FRAME_BODY_OFFSET_NED,
        mavlink2.MAV_FRAME_BODY_FRD,
        mavlink2.MAV_FRAME_LOCAL_FRD,
        mavlink2.MAV_FRAME_LOCAL_FLU,
    }
)
"""Frames whose x/y/z are metres (x/y sent as metres * 1e4 in MISSION_ITEM_INT)."""

LOCAL_INT_SCALE = 1e4
"""MISSION_ITEM_INT x/y units per metre in local frames (spec: metres * 1e4)."""

DEG_E7 = 1e7
"""degE7 units per degree."""

_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1


def is_valid_frame(frame: int) -> bool:
    """True if ``frame`` is a defined, non-reserved MAV_FRAME value of the dialect."""
    entry = mavlink2.enums["MAV_FRAME"].get(frame)
    if entry is None or frame == mavlink2.MAV_FRAME_ENUM_END:
        return False
    return "RESERVED" not in entry.name


def is_nav_command(command: int) -> bool:
    """True for MAV_CMD_NAV_* commands known to the dialect (not NAV_LAST)."""
    entry = mavlink2.enums["MAV_CMD"].get(command)
    return (
        entry is not None
        and entry.name.startswith("MAV_CMD_NAV_")
        and command != mavlink2.MAV_CMD_NAV_LAST
    )


def position_params(command: int) -> frozenset[int]:
    """Which of params 5, 6, 7 carry a position for a NAV command (empty otherwise).

    Taken from the dialect's parameter labels: a NAV command's param5/6/7 is
    positional unless labelled "Empty" or "Reserved" (so RTL has none and
    NAV_CONTINUE_AND_CHANGE_ALT only param 7).
    """
    if not is_nav_command(command):
        return frozenset()
    entry = mavlink2.enums["MAV_CMD"][command]
    labels = getattr(entry, "param", {}) or {}
    out = set()
    for index in (5, 6, 7):
        label = str(labels.get(index, "")).strip().lower()
        if label and not label.startswith(("empty", "reserved")):
            out.add(index)
    return frozenset(out)


def deg_to_e7(deg: float) -> int:
    """Degrees (float) -> degE7 (int), rounded to nearest."""
    return int(round(deg * DEG_E7))


def e7_to_deg(e7: float) -> float:
    """degE7 -> degrees (float)."""
    return e7 / DEG_E7


def _to_int32(value: float, what: str) -> int:
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{what} {value!r} cannot be encoded in an int32 field")
    out = int(round(value))
    if not _INT32_MIN <= out <= _INT32_MAX:
        raise ValueError(f"{what} {value!r} is outside the int32 range")
    return out


def encode_xy(frame: int, value: float) -> int:
    """Encode a stored x/y value of ``frame`` into a MISSION_ITEM_INT int32 field.

    Global: already degE7, rounded. Local: metres -> metres * 1e4. Other: as-is.
    Raises ValueError for NaN/inf or an int32 overflow.
    """
    if frame in LOCAL_FRAMES:
        return _to_int32(value * LOCAL_INT_SCALE, "local x/y (m)")
    return _to_int32(value, "x/y")


def decode_xy(frame: int, value: int) -> float | int:
    """Inverse of ``encode_xy``: MISSION_ITEM_INT int32 field -> stored x/y value."""
    if frame in LOCAL_FRAMES:
        return value / LOCAL_INT_SCALE
    return int(value)


@dataclass(frozen=True)
class MissionItem:
    """One mission item (a MAV_CMD with 7 params) as carried by MISSION_ITEM_INT.

    Attributes:
        seq: index within the mission, from 0.
        frame: MAV_FRAME of x/y/z.
        command: MAV_CMD id (unknown ids are allowed; the vehicle decides).
        current: 1 if this is the current item (download) / the home row (WPL).
        autocontinue: 1 to continue to the next item when this one completes.
        param1..param4: command-specific floats (NaN allowed: "use default").
        x: latitude degE7 (int) in global frames, metres in local frames, param5
            as-is otherwise.
        y: longitude degE7 (int) in global frames, metres in local frames, param6
            as-is otherwise.
        z: altitude / z in metres in position frames, param7 otherwise.
        mission_type: MAV_MISSION_TYPE (0 = flight plan).
    """

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: float = 0
    y: float = 0
    z: float = 0.0
    mission_type: int = mavlink2.MAV_MISSION_TYPE_MISSION

    @property
    def is_global(self) -> bool:
        """True if x/y are latitude/longitude in degE7."""
        return self.frame in GLOBAL_FRAMES

    @property
    def lat_deg(self) -> float:
        """Latitude in degrees (global frames only; ValueError otherwise)."""
        if not self.is_global:
            raise ValueError(f"frame {self.frame} is not a global frame")
        return e7_to_deg(self.x)

    @property
    def lon_deg(self) -> float:
        """Longitude in degrees (global frames only; ValueError otherwise)."""
        if not self.is_global:
            raise ValueError(f"frame {self.frame} is not a global frame")
        return e7_to_deg(self.y)

    @property
    def params(self) -> tuple[float, float, float, float, float, float, float]:
        """(param1..param4, param5, param6, param7) in file units: degrees for the
        lat/lon of global frames, metres for local frames."""
        if self.is_global:
            p5, p6 = e7_to_deg(self.x), e7_to_deg(self.y)
        else:
            p5, p6 = float(self.x), float(self.y)
        return (self.param1, self.param2, self.param3, self.param4, p5, p6, float(self.z))

    @classmethod
    def from_params(
        cls,
        seq: int,
        frame: int,
        command: int,
        params: tuple[float, ...] | list[float],
        *,
        current: int = 0,
        autocontinue: int = 1,
        mission_type: int = mavlink2.MAV_MISSION_TYPE_MISSION,
    ) -> "MissionItem":
        """Build from 7 params in file units (degrees for global lat/lon, metres local).

        NaN lat/lon in a global frame is kept as a float NaN (not encodable; the
        file parsers reject it for NAV commands before getting here).
        """
        if len(params) != 7:
            raise ValueError(f"expected 7 params, got {len(params)}")
        p1, p2, p3, p4, p5, p6, p7 = (float(p) for p in params)
        if frame in GLOBAL_FRAMES:
            x = deg_to_e7(p5) if math.isfinite(p5) else p5
            y = deg_to_e7(p6) if math.isfinite(p6) else p6
        elif frame in LOCAL_FRAMES:
            x, y = p5, p6
        else:
            x = int(round(p5)) if math.isfinite(p5) and p5 == int(p5) else p5
            y = int(round(p6)) if math.isfinite(p6) and p6 == int(p6) else p6
        return cls(
            seq=seq,
            frame=frame,
            command=command,
            current=current,
            autocontinue=autocontinue,
            param1=p1,
            param2=p2,
            param3=p3,
            param4=p4,
            x=x,
            y=y,
            z=p7,
            mission_type=mission_type,
        )

    def to_mavlink(
        self, mav: mavlink2.MAVLink | None, target_system: int, target_component: int,
        *, current: int | None = None,
    ) -> mavlink2.MAVLink_mission_item_int_message:
        """Build the MISSION_ITEM_INT message for this item (not sent, not packed; ``mav`` is
        not needed and may be None). ``current`` overrides the item's own flag.

        Raises ValueError if x/y cannot be encoded (NaN, int32 overflow).
        """
        return mavlink2.MAVLink_mission_item_int_message(
            target_system,
            target_component,
            self.seq,
            self.frame,
            self.command,
            self.current if current is None else int(current),
            self.autocontinue,
            self.param1,
            self.param2,
            self.param3,
            self.param4,
            encode_xy(self.frame, self.x),
            encode_xy(self.frame, self.y),
            self.z,
            self.mission_type,
        )

    @classmethod
    def from_mavlink(cls, msg) -> "MissionItem":
        """Build from a received MISSION_ITEM_INT, or a legacy MISSION_ITEM (float
        x/y: degrees in global frames, which are converted to degE7).

        Raises TypeError for any other message type.
        """
        mtype = msg.get_type()
        if mtype == "MISSION_ITEM_INT":
            x = decode_xy(msg.frame, msg.x)
            y = decode_xy(msg.frame, msg.y)
        elif mtype == "MISSION_ITEM":
            if msg.frame in GLOBAL_FRAMES:
                x = deg_to_e7(msg.x) if math.isfinite(msg.x) else float(msg.x)
                y = deg_to_e7(msg.y) if math.isfinite(msg.y) else float(msg.y)
            else:
                x, y = float(msg.x), float(msg.y)
        else:
            raise TypeError(f"expected MISSION_ITEM_INT or MISSION_ITEM, got {mtype}")
        return cls(
            seq=msg.seq,
            frame=msg.frame,
            command=msg.command,
            current=msg.current,
            autocontinue=msg.autocontinue,
            param1=float(msg.param1),
            param2=float(msg.param2),
            param3=float(msg.param3),
            param4=float(msg.param4),
            x=x,
            y=y,
            z=float(msg.z),
            mission_type=getattr(msg, "mission_type", mavlink2.MAV_MISSION_TYPE_MISSION),
        )
