"""Connection URLs of the ground-station link: ``udpin:HOST:PORT`` (listen, like
QGroundControl on 14550), ``udpout:HOST:PORT`` (we send first) and ``udp:HOST:PORT``
(pymavlink mavutil's alias of udpin)."""
from __future__ import annotations

from .errors import LinkError

DEFAULT_URL = "udpin:0.0.0.0:14550"
"""Where a ground station listens (QGroundControl's and MAVProxy's port): one program at a time."""
PEER_URL = "udpout:127.0.0.1:18570"
"""The autopilot's own GCS port (instance 0; 18570 + i): a client that sends there becomes one
of its peers and gets the telemetry and every answer too (PX4 SITL's 18570), so any number of
command clients, the logger and the live view can run next to QGroundControl or MAVProxy on
14550 without taking its port or each other's messages. The CLI's default."""
URL_KINDS = ("udpin", "udpout", "udp")


def parse_url(url: str) -> tuple[str, str, int]:
    """``(kind, host, port)`` of a connection URL, kind ``udpin`` or ``udpout`` (``udp`` is
    udpin); raises LinkError saying what is wrong. Port 0 (any free port) only to listen."""
    kind, sep, rest = url.partition(":")
    host, sep2, port = rest.rpartition(":")
    if not sep or kind not in URL_KINDS or not sep2 or not host:
        raise LinkError(f"bad connection URL {url!r}: expected udpin:HOST:PORT, udpout:HOST:PORT "
                        "or udp:HOST:PORT (e.g. udpin:0.0.0.0:14550)")
    try:
        p = int(port)
    except ValueError:
        raise LinkError(f"bad connection URL {url!r}: port {port!r} is not a number") from None
    if not (0 < p < 65536 or (p == 0 and kind != "udpout")):
        raise LinkError(f"bad connection URL {url!r}: port {p} out of range")
    return ("udpout" if kind == "udpout" else "udpin"), host, p


def check_url(url: str) -> str:
    """Validate a connection URL (see :func:`parse_url`); returns it unchanged."""
    parse_url(url)
    return url
