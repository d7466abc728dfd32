"""The ground-station MAVLink link: one vehicle over a connection URL.

``Link(url)`` opens ``udpin:HOST:PORT`` (listen; the vehicle streams to us, like
QGroundControl on 14550), ``udpout:HOST:PORT`` (we send first) or ``udp:HOST:PORT`` (the
alias of udpin pymavlink's mavutil knows). MAVLink 2, common dialect; we are sysid 255,
compid 190 (MAV_COMP_ID_MISSIONPLANNER) and send a GCS HEARTBEAT at ``heartbeat_hz`` (1 Hz).

One job a module:

* :mod:`.urls`          connection URLs (``check_url``, ``parse_url``, ``DEFAULT_URL``);
* :mod:`.errors`        ``LinkError`` and its kinds, ``command_error``;
* :mod:`.values`        ``CommandResult``, ``ParamValue``, command and PX4 mode names;
* :mod:`.stats`         ``SeqTracker``: message counts, sequence gaps, rate;
* :mod:`.transactions`  ``CommandTransaction``: a command's re-send / answer logic (no IO);
* :mod:`.connection`    ``Connection``: the socket, bookkeeping, addressing, bounded waits;
* :mod:`.vehicle`       ``Link``: commands, parameters, missions and signing over a Connection;
* :mod:`.open`          ``open_link``: a Link to one vehicle (``sysid``, or the only one heard).

Every error is a ``LinkError`` with a one-line ``str()`` (for example "no heartbeat from
udpin:0.0.0.0:14550 within 5 s").
"""
from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.modes import (MODE_ALIASES, PX4_MODES, UnknownMode, heartbeat_mode, is_armed,
                                  px4_mode_name)
from ftsitl.mavlink.params import INT_PARAM_TYPES, param_decode, param_encode, uses_bytewise
from ftsitl.mavlink.ports import AUTOPILOT_COMPID, GCS_COMPID, GCS_SYSID
from ftsitl.mavlink.text import StatusText, StatusTextAssembler
from ftsitl.mavlink.text import c_string as param_name

from .connection import POLL_S, Address, Connection
from .errors import (CommandDenied, CommandError, CommandFailed, CommandTimeout, CommandUnsupported,
                     LinkError, LinkTimeout, MissionError, ParamError, ParamNotFound, ParamRejected,
                     SigningRefused, command_error)
from .stats import RATE_WINDOW_S, SeqTracker
from .transactions import COMMAND_TIMEOUT_S, COMMAND_TRIES, CommandTransaction
from .urls import DEFAULT_URL, PEER_URL, check_url, parse_url
from .values import RESULT_NAMES, CommandResult, ParamValue, command_name, px4_mode
from .vehicle import PARAM_TIMEOUT_S, PARAM_TRIES, REASON_WAIT_S, Link

__all__ = [
    "DEFAULT_URL", "PEER_URL", "GCS_SYSID", "GCS_COMPID", "AUTOPILOT_COMPID", "Link", "Connection", "Address",
    "LinkError", "LinkTimeout", "CommandError", "CommandDenied", "CommandUnsupported", "CommandFailed",
    "CommandTimeout", "ParamError", "ParamNotFound", "ParamRejected", "MissionError", "SigningRefused",
    "CommandResult",
    "ParamValue", "StatusText", "StatusTextAssembler", "CommandTransaction", "SeqTracker", "check_url",
    "parse_url", "param_encode", "param_decode", "px4_mode", "px4_mode_name", "heartbeat_mode", "is_armed",
    "uses_bytewise", "command_name", "command_error", "PX4_MODES", "MODE_ALIASES", "UnknownMode",
    "INT_PARAM_TYPES", "param_name", "mavlink2", "RESULT_NAMES", "COMMAND_TIMEOUT_S", "COMMAND_TRIES",
    "PARAM_TIMEOUT_S", "PARAM_TRIES", "POLL_S", "REASON_WAIT_S", "RATE_WINDOW_S",
]
