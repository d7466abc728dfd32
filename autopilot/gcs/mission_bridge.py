"""Mission items as the mission protocol stores them -> the navigator's NavItems.

``nav_items(stored)`` maps each :class:`autopilot.gcs.mission_server.StoredItem` (in
upload order; NavItem.seq = the MAVLink seq) to a :class:`NavItem` in the paper frame
(positions through :func:`autopilot.wire.mission_position`; global frames carry degE7, and
latitude = longitude = 0 means "no horizontal position"):

    NAV_WAYPOINT (16)       WAYPOINT, or LOITER_TIME when param1 (hold, s) > 0
    NAV_LOITER_TIME (19)    LOITER_TIME, value = param1 (s)
    NAV_TAKEOFF (22)        TAKEOFF to the item's altitude
    NAV_LAND (21)           LAND
    NAV_RETURN_TO_LAUNCH    RTL
    DO_CHANGE_SPEED (178)   SPEED, value = param2 (m/s)

Other commands raise ValueError (the server's validation refuses them before this).

``validator(limits, home)`` is the vehicle's item check for the mission server: the
protocol checks of ``default_validate`` (command, frame, NaN / out-of-range coordinates),
then the vehicle's position limits (:class:`autopilot.flight.geofence.PositionLimits`, the
same check as for commands and setpoints): a WAYPOINT / LOITER_TIME / TAKEOFF whose altitude
above home is below 0.3 m (at or under the ground: a waypoint there flies the vehicle into
it) or
above MIS_ALT_MAX (or GF_MAX_VER_DIST) is refused with MAV_MISSION_INVALID_PARAM7 and the
reason in a STATUSTEXT ("Mission item N rejected: ..."), one beyond GF_MAX_HOR_DIST with
MAV_MISSION_INVALID_PARAM5_X, a non-finite hold time (param1) or speed (DO_CHANGE_SPEED
param2) with INVALID_PARAM1 / PARAM2 (the previous mission is kept). A NAV_LAND in
MAV_FRAME_MISSION is accepted: land where the vehicle is. Item 0 as a WAYPOINT at home level in
a global frame is the home row of a QGC WPL file (MAVProxy's ``wp load`` sends it): taken as
home, as ArduPilot does, not flown (:func:`is_home_row`).
"""
from __future__ import annotations

import math

from ftsitl.mavlink import mavlink2

from .. import wire  # noqa: E402
from ..flight.navigator import ItemKind, NavItem  # noqa: E402
from .mission_server import GLOBAL_FRAMES, default_validate  # noqa: E402

TAKEOFF_MIN_M = 0.3


def is_home_row(it, home=None) -> bool:
    """Item 0 as a WAYPOINT at home level in a global frame: the home row of a QGC WPL file,
    which MAVProxy's ``wp load`` uploads as item 0 (ArduPilot's convention: item 0 is home).
    It is taken as home, not flown: flying to it would fly the vehicle into the ground."""
    if it.seq != 0 or it.command != mavlink2.MAV_CMD_NAV_WAYPOINT or it.frame not in GLOBAL_FRAMES:
        return False
    lat, lon = (math.nan, math.nan) if it.x == 0 and it.y == 0 else (it.x * 1e-7, it.y * 1e-7)
    _, _, z = wire.mission_position(it.frame, lat, lon, float(it.z), home)
    return math.isfinite(z) and abs(z) < TAKEOFF_MIN_M


def nav_item(it, home=None) -> NavItem:
    c = it.command
    if is_home_row(it, home):
        return NavItem(it.seq, ItemKind.SPEED, value=-1.0)      # home: no step, reached at once
    if c == mavlink2.MAV_CMD_DO_CHANGE_SPEED:
        return NavItem(it.seq, ItemKind.SPEED, value=float(it.param2))
    if c == mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        return NavItem(it.seq, ItemKind.RTL)
    if it.frame in GLOBAL_FRAMES:   # stored as degE7; 0, 0 = no horizontal position
        lat, lon = (math.nan, math.nan) if it.x == 0 and it.y == 0 else (it.x * 1e-7, it.y * 1e-7)
        x, y, z = wire.mission_position(it.frame, lat, lon, float(it.z), home)
    else:
        x, y, z = wire.mission_position(it.frame, float(it.x), float(it.y), float(it.z), home)
    if c == mavlink2.MAV_CMD_NAV_LAND:
        return NavItem(it.seq, ItemKind.LAND, x, y, z)
    if c == mavlink2.MAV_CMD_NAV_TAKEOFF:
        return NavItem(it.seq, ItemKind.TAKEOFF, x, y, z)
    if c == mavlink2.MAV_CMD_NAV_LOITER_TIME or (c == mavlink2.MAV_CMD_NAV_WAYPOINT and it.param1 > 0):
        return NavItem(it.seq, ItemKind.LOITER_TIME, x, y, z, value=float(it.param1))
    if c == mavlink2.MAV_CMD_NAV_WAYPOINT:
        return NavItem(it.seq, ItemKind.WAYPOINT, x, y, z, value=0.0)
    raise ValueError(f"mission command {c} is not supported")


def nav_items(stored, home=None) -> list[NavItem]:
    return [nav_item(it, home) for it in stored]


def validator(limits, home=None):
    """The mission server's ``validate(item) -> MAV_MISSION_RESULT`` (see the module doc);
    ``limits`` (giving the :class:`~autopilot.flight.geofence.PositionLimits` in force) and
    ``home`` are callables so parameter changes apply to the next upload."""
    def validate(it) -> int:
        if it.command == mavlink2.MAV_CMD_NAV_LAND and it.frame == mavlink2.MAV_FRAME_MISSION:
            return mavlink2.MAV_MISSION_ACCEPTED      # "land here": no position needed
        result = default_validate(it)
        if result != mavlink2.MAV_MISSION_ACCEPTED:
            return result
        if it.command == mavlink2.MAV_CMD_DO_CHANGE_SPEED and not math.isfinite(it.param2):
            return mavlink2.MAV_MISSION_INVALID_PARAM2
        where_home = home() if home else None
        if is_home_row(it, where_home):
            return mavlink2.MAV_MISSION_ACCEPTED
        try:
            nav = nav_item(it, where_home)
        except ValueError:
            return mavlink2.MAV_MISSION_UNSUPPORTED
        if nav.kind in (ItemKind.WAYPOINT, ItemKind.LOITER_TIME, ItemKind.TAKEOFF):
            if not math.isfinite(nav.value):
                return mavlink2.MAV_MISSION_INVALID_PARAM1
            if math.isfinite(nav.z):
                lim = limits()
                x = 0.0 if math.isnan(nav.x) else nav.x      # NaN x, y: "where the vehicle is"
                y = 0.0 if math.isnan(nav.y) else nav.y
                why = lim.check(x, y, nav.z)
                if why is not None:
                    horizontal_ok = lim.check(x, y, min(max(nav.z, 0.0), lim.top)) is None
                    return (mavlink2.MAV_MISSION_INVALID_PARAM7 if horizontal_ok
                            else mavlink2.MAV_MISSION_INVALID_PARAM5_X), why
                if nav.z < TAKEOFF_MIN_M:
                    # a waypoint at ground level flies the vehicle into the ground (item 0 at
                    # home level, a WPL file's home row, was taken as home above)
                    return mavlink2.MAV_MISSION_INVALID_PARAM7, (
                        f"{nav.z:.2f} m above home: into the ground (min {TAKEOFF_MIN_M:g} m; "
                        "land with NAV_LAND)")
        return mavlink2.MAV_MISSION_ACCEPTED
    return validate
