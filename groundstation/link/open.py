"""Open a :class:`~.vehicle.Link` to one vehicle: the ground-station commands' way in
(``groundstation.commands``, the live view). On a URL where several vehicles stream, the one
asked for (``sysid``), or the only one heard, else an error naming them.

A vehicle's heartbeat comes once a second (MAVLink's 1 Hz, PX4's and ArduPilot's too). So
that a command does not wait for the next one, the link asks for it with
MAV_CMD_REQUEST_MESSAGE as soon as it hears anything else of that autopilot (its telemetry),
as QGroundControl and MAVSDK ask for what they need on connecting; a vehicle that refuses
(a signing key the link lacks) or ignores the request is heard at its next heartbeat."""
from __future__ import annotations

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.ports import AUTOPILOT_COMPID

from .errors import LinkError, LinkTimeout
from .urls import PEER_URL, parse_url
from .vehicle import Link

HEARTBEAT_PERIOD_S = 1.0    # MAVLink's heartbeat period: every vehicle on a link is heard within it
WINDOW_MARGIN_S = 0.1       # on top of it, for a heartbeat a little late
ACK_WAIT_S = 0.3            # how long the request's COMMAND_ACK is waited for (not to be taken
                            # later for the answer to a command of the caller's)


def open_link(url: str = PEER_URL, timeout: float = 5.0, sysid: int | None = None, **kw) -> Link:
    """A Link to one vehicle that has heard its heartbeat (LinkTimeout naming the URL if not).

    ``sysid``: that vehicle (its MAV_SYS_ID); None = the only vehicle on the link. On a
    listening URL (``udpin``, where several vehicles can stream, e.g. ``groundstation sitl
    --count N`` to 14550) the link then listens until one heartbeat period (plus
    WINDOW_MARGIN_S) has passed since it opened, and raises :class:`LinkError` naming the
    vehicles heard when there are several. The heartbeat is asked for (module docstring)."""
    if sysid is not None and not 1 <= sysid <= 254:
        raise LinkError(f"--sysid {sysid}: expected 1..254")
    link = Link(url, target_system=sysid, **kw)
    opened = link.clock()
    try:
        if sysid is not None:
            try:
                _wait_heartbeat(link, timeout)
            except LinkTimeout:
                seen = vehicles_heard(link)
                raise LinkTimeout(f"no heartbeat from vehicle {sysid} at {url} within {timeout:g} s"
                                  + (f" (heard: {', '.join(map(str, seen))})" if seen else "")) from None
        else:
            _wait_heartbeat(link, timeout)
            if parse_url(link.url)[0] == "udpin":        # a listening URL: several may stream here
                link.spin(opened + HEARTBEAT_PERIOD_S + WINDOW_MARGIN_S - link.clock())
                seen = vehicles_heard(link)
                if len(seen) > 1:
                    raise LinkError(f"{len(seen)} vehicles at {url}: {', '.join(map(str, seen))}; "
                                    f"say which with --sysid N")
    except BaseException:
        link.close()
        raise
    return link


def _wait_heartbeat(link: Link, timeout: float):
    """``link.wait_heartbeat(timeout)``, asking each autopilot heard (of ``target_system`` if
    set) for its HEARTBEAT once, on its first message before a heartbeat of it came; then, if
    it was asked, its COMMAND_ACK to the request is read (up to ACK_WAIT_S)."""
    asked: set[tuple[int, int]] = set()

    def ask(m):
        src = (m.get_srcSystem(), m.get_srcComponent())
        if (src[1] != AUTOPILOT_COMPID or src in asked or src in link.heartbeats
                or (link.target_system is not None and src[0] != link.target_system)):
            return
        asked.add(src)
        link.send(link.mav.command_long_encode(src[0], src[1], mavlink2.MAV_CMD_REQUEST_MESSAGE, 0,
                                               mavlink2.MAVLINK_MSG_ID_HEARTBEAT, 0, 0, 0, 0, 0, 0),
                  to=link.addresses.get(src))

    listener = link.add_listener(ask)
    try:
        hb = link.wait_heartbeat(timeout)
    finally:
        link.remove_listener(listener)
    src = (hb.get_srcSystem(), hb.get_srcComponent())
    if src in asked:
        def its_ack(m):
            return (m.get_type() == "COMMAND_ACK" and m.command == mavlink2.MAV_CMD_REQUEST_MESSAGE
                    and (m.get_srcSystem(), m.get_srcComponent()) == src)
        link.wait_for(its_ack, ACK_WAIT_S, raise_on_timeout=False)
    return hb


def vehicles_heard(link: Link) -> list[int]:
    """Sysids of the vehicles (autopilots, not ground stations) whose heartbeat the link heard."""
    return sorted({src for (src, comp), hb in link.heartbeats.items()
                   if comp == AUTOPILOT_COMPID and hb.type != mavlink2.MAV_TYPE_GCS})


__all__ = ["open_link", "vehicles_heard"]
