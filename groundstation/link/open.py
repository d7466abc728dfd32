"""Open a :class:`~.vehicle.Link` to one vehicle: the ground-station commands' way in
(``groundstation.commands``, the live view). On a URL where several vehicles stream, the one
asked for (``sysid``), or the only one heard, else an error naming them."""
from __future__ import annotations

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.ports import AUTOPILOT_COMPID

from .errors import LinkError, LinkTimeout
from .urls import PEER_URL, parse_url
from .vehicle import Link


def open_link(url: str = PEER_URL, timeout: float = 5.0, sysid: int | None = None, **kw) -> Link:
    """A Link to one vehicle that has heard its heartbeat (LinkTimeout naming the URL if not).

    ``sysid``: that vehicle (its MAV_SYS_ID); None = the only vehicle on the link. On a
    listening URL (``udpin``, where several vehicles can stream, e.g. ``groundstation sitl
    --count N`` to 14550) the link then listens for one heartbeat period of the first vehicle
    (until its second heartbeat) and raises :class:`LinkError` naming the vehicles heard when
    there are several."""
    if sysid is not None and not 1 <= sysid <= 254:
        raise LinkError(f"--sysid {sysid}: expected 1..254")
    link = Link(url, target_system=sysid, **kw)
    try:
        if sysid is not None:
            try:
                link.wait_heartbeat(timeout)
            except LinkTimeout:
                seen = vehicles_heard(link)
                raise LinkTimeout(f"no heartbeat from vehicle {sysid} at {url} within {timeout:g} s"
                                  + (f" (heard: {', '.join(map(str, seen))})" if seen else "")) from None
        else:
            first = link.wait_heartbeat(timeout).get_srcSystem()
            if parse_url(link.url)[0] == "udpin":        # a listening URL: several may stream here
                link.wait_for(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcSystem() == first
                              and m.get_srcComponent() == AUTOPILOT_COMPID, 2.0, raise_on_timeout=False)
                seen = vehicles_heard(link)
                if len(seen) > 1:
                    raise LinkError(f"{len(seen)} vehicles at {url}: {', '.join(map(str, seen))}; "
                                    f"say which with --sysid N")
    except BaseException:
        link.close()
        raise
    return link


def vehicles_heard(link: Link) -> list[int]:
    """Sysids of the vehicles (autopilots, not ground stations) whose heartbeat the link heard."""
    return sorted({src for (src, comp), hb in link.heartbeats.items()
                   if comp == AUTOPILOT_COMPID and hb.type != mavlink2.MAV_TYPE_GCS})


__all__ = ["open_link", "vehicles_heard"]
