"""Mission files and the GCS side of the MAVLink mission protocol (no sockets here).

Modules: ``items`` (MissionItem), ``qgc_wpl`` and ``qgc_plan`` (file formats),
``files`` (load_mission), ``square`` (demo mission), ``client`` (protocol state machine),
``errors`` (MissionFileError).
"""

from ftsitl.mavlink.mission import MissionItem

from .errors import MissionFileError
from .files import load_mission, parse_mission
from .qgc_plan import format_plan, load_plan, parse_plan, save_plan
from .qgc_wpl import format_wpl, load_wpl, parse_wpl, save_wpl
from .square import square_mission

__all__ = [
    "MissionFileError",
    "MissionItem",
    "format_plan",
    "format_wpl",
    "load_mission",
    "load_plan",
    "load_wpl",
    "parse_mission",
    "parse_plan",
    "parse_wpl",
    "save_plan",
    "save_wpl",
    "square_mission",
]
