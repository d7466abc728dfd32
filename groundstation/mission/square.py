"""A square demo mission around a home position."""

from __future__ import annotations

import math

from ftsitl.mavlink.mission import MissionItem, deg_to_e7, mavlink2

EARTH_RADIUS_M = 6378137.0
"""WGS-84 equatorial radius, used for the flat-earth offset."""

SPEED_TYPE_GROUND = 1
"""DO_CHANGE_SPEED param1: 1 = ground speed (0 = airspeed)."""


def offset_deg(lat_deg: float, lon_deg: float, north_m: float, east_m: float) -> tuple[float, float]:
    """Flat-earth offset: the point ``north_m``, ``east_m`` metres from (lat, lon), in degrees.

    Good to well under a metre for offsets of a few km away from the poles.
    """
    dlat = math.degrees(north_m / EARTH_RADIUS_M)
    dlon = math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(lat_deg))))
    return lat_deg + dlat, lon_deg + dlon


def square_mission(
    side_m: float, alt_m: float, home_lat: float, home_lon: float, speed_m_s: float
) -> list[MissionItem]:
    """A 7-item square with home at its south-west corner.

    Items (seq): 0 NAV_TAKEOFF to ``alt_m`` over home; 1 DO_CHANGE_SPEED ground speed
    ``speed_m_s`` (frame MISSION); 2..4 NAV_WAYPOINT at the north-west, north-east and
    south-east corners; 5 NAV_WAYPOINT back at the start corner (home); 6 NAV_LAND at
    home. Positions are in MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (6): degE7 lat/lon, altitude
    in metres above home. ``side_m`` is the side length in metres.
    """
    if not (side_m > 0 and alt_m > 0 and speed_m_s > 0):
        raise ValueError("side_m, alt_m and speed_m_s must be positive")
    if not (-90.0 < home_lat < 90.0 and -180.0 <= home_lon <= 180.0):
        raise ValueError(f"home ({home_lat}, {home_lon}) is not a valid position")
    frame = mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    corners_ne = [(side_m, 0.0), (side_m, side_m), (0.0, side_m), (0.0, 0.0)]

    def at(seq: int, command: int, north: float, east: float, z: float) -> MissionItem:
        lat, lon = offset_deg(home_lat, home_lon, north, east)
        return MissionItem(seq=seq, frame=frame, command=command, x=deg_to_e7(lat), y=deg_to_e7(lon), z=z)

    items = [
        at(0, mavlink2.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, alt_m),
        MissionItem(
            seq=1,
            frame=mavlink2.MAV_FRAME_MISSION,
            command=mavlink2.MAV_CMD_DO_CHANGE_SPEED,
            param1=float(SPEED_TYPE_GROUND),
            param2=float(speed_m_s),
            param3=-1.0,  # throttle: no change
        ),
    ]
    for north, east in corners_ne:
        items.append(at(len(items), mavlink2.MAV_CMD_NAV_WAYPOINT, north, east, alt_m))
    items.append(at(len(items), mavlink2.MAV_CMD_NAV_LAND, 0.0, 0.0, 0.0))
    return items
