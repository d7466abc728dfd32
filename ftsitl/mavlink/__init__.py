"""The MAVLink layer the plant, the autopilot and the ground station share.

It depends on pymavlink only and holds protocol conventions, never physics or control:

- :mod:`.dialect`: MAVLink 2, the common dialect (``mavlink2``), set once for the process.
- :mod:`.datagram`: whole-datagram parsing with counted drops; packing on a link's sequence.
- :mod:`.text`: NUL-terminated names, STATUSTEXT chunks (send and reassemble).
- :mod:`.params`: PX4's bytewise encoding of integer parameters.
- :mod:`.modes`: PX4 custom modes in HEARTBEAT.custom_mode.
- :mod:`.mission`: the mission item model and its MISSION_ITEM(_INT) codec.
- :mod:`.ports`: instances, system and component ids, UDP ports, the default home.
- :mod:`.logs`: the binary logs the nodes write (self-describing float64 rows) and their reader.

Frame conversions (the paper's z-up frame to NED/FRD) are NOT here: each side keeps its own,
so that a sign error cannot cancel out (``sitl_plant/wire.py``, ``autopilot/wire.py``).
"""
from .dialect import mavlink2

__all__ = ["mavlink2"]
