"""MAVLink 2 and the common dialect, for every module of the project.

``MAVLINK20`` makes pymavlink's ``mavutil`` speak MAVLink 2 (it tests only that the variable
exists); it must be set before ``mavutil`` is first imported, so it is set here, once, and
every module takes the dialect from here instead of setting it itself.
"""
import os

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402


def enum_name(enum: str, value: int) -> str:
    """The name of ``value`` in the MAVLink enum ``enum`` without the enum's prefix
    (``enum_name("MAV_SEVERITY", 4)`` is ``"WARNING"``); ``str(value)`` for a value the enum
    does not have."""
    entry = mavlink2.enums[enum].get(value)
    return entry.name.removeprefix(enum + "_") if entry is not None else str(value)


__all__ = ["mavlink2", "enum_name"]
