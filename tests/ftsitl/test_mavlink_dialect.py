"""MAVLink 2 for the whole process, and enum values by name."""
from __future__ import annotations

import os

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.dialect import enum_name


def test_mavlink2_is_set_for_mavutil():
    assert os.environ.get("MAVLINK20") and mavlink2.WIRE_PROTOCOL_VERSION == "2.0"


def test_enum_names_without_their_prefix():
    assert enum_name("MAV_SEVERITY", mavlink2.MAV_SEVERITY_WARNING) == "WARNING"
    assert enum_name("MAV_PARAM_TYPE", mavlink2.MAV_PARAM_TYPE_REAL32) == "REAL32"
    assert enum_name("MAV_CMD", mavlink2.MAV_CMD_NAV_TAKEOFF) == "NAV_TAKEOFF"
    assert enum_name("MAV_RESULT", mavlink2.MAV_RESULT_IN_PROGRESS) == "IN_PROGRESS"
    assert enum_name("MAV_CMD", 65123) == "65123"
