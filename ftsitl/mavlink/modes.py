"""PX4's custom modes: HEARTBEAT.custom_mode = main << 16 | sub << 24.

main: 1 MANUAL, 2 ALTCTL, 3 POSCTL, 4 AUTO, 5 ACRO, 6 OFFBOARD, 7 STABILIZED;
AUTO sub: 1 READY, 2 TAKEOFF, 3 LOITER, 4 MISSION, 5 RTL, 6 LAND, 8 FOLLOW_TARGET, 9 PRECLAND.
"""
from __future__ import annotations

from .dialect import mavlink2

PX4_MAIN_AUTO = 4
PX4_MAIN_OFFBOARD = 6
PX4_MODES: dict[str, tuple[int, int]] = {
    "MANUAL": (1, 0), "ALTCTL": (2, 0), "POSCTL": (3, 0),
    "AUTO.READY": (4, 1), "AUTO.TAKEOFF": (4, 2), "AUTO.LOITER": (4, 3), "AUTO.MISSION": (4, 4),
    "AUTO.RTL": (4, 5), "AUTO.LAND": (4, 6), "AUTO.FOLLOW_TARGET": (4, 8), "AUTO.PRECLAND": (4, 9),
    "ACRO": (5, 0), "OFFBOARD": (6, 0), "STABILIZED": (7, 0),
}
MODE_ALIASES = {
    "HOLD": "AUTO.LOITER", "LOITER": "AUTO.LOITER", "MISSION": "AUTO.MISSION", "RTL": "AUTO.RTL",
    "RETURN": "AUTO.RTL", "LAND": "AUTO.LAND", "TAKEOFF": "AUTO.TAKEOFF", "READY": "AUTO.READY",
    "POSITION": "POSCTL", "ALTITUDE": "ALTCTL", "STABILIZE": "STABILIZED",
}


class UnknownMode(ValueError):
    """A mode name that is not one of PX4's (the message lists them)."""


def custom_mode(main: int, sub: int = 0) -> int:
    return (main << 16) | (sub << 24)


def split_custom_mode(custom: int) -> tuple[int, int]:
    return (custom >> 16) & 0xFF, (custom >> 24) & 0xFF


def px4_mode(name: str) -> tuple[int, int]:
    """(main, sub) of a PX4 mode name (case-insensitive; HOLD, MISSION, RTL ... accepted)."""
    key = name.strip().upper()
    key = MODE_ALIASES.get(key, key)
    if key not in PX4_MODES:
        names = ", ".join(list(PX4_MODES) + list(MODE_ALIASES))
        raise UnknownMode(f"unknown mode {name!r}; PX4 modes: {names}")
    return PX4_MODES[key]


def px4_mode_name(custom: int) -> str:
    """PX4 name of a HEARTBEAT custom_mode."""
    main, sub = split_custom_mode(custom)
    for name, (m, s) in PX4_MODES.items():
        if m == main and (s == sub or (s == 0 and m != PX4_MAIN_AUTO)):
            return name
    return f"custom {main}/{sub}"


def heartbeat_mode(hb) -> str:
    """Human mode name from a HEARTBEAT (PX4 names for PX4 and generic autopilots)."""
    if hb.base_mode & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and hb.autopilot in (
            mavlink2.MAV_AUTOPILOT_PX4, mavlink2.MAV_AUTOPILOT_GENERIC):
        return px4_mode_name(hb.custom_mode)
    return f"base {hb.base_mode} custom {hb.custom_mode}"


def is_armed(hb) -> bool:
    return bool(hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
