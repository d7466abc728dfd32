"""One ground-station link of the autopilot: a UDP socket, its default remote, the peers
heard on it and its own MAVLink sequence.

Like PX4 SITL the default links send telemetry to 127.0.0.1:14550 from local port 18570 + i
and to 127.0.0.1:(14540 + i) from 14580 + i (``--gcs-port REMOTE[:LOCAL]`` replaces them;
LOCAL 0 = any free port). Every address that sends a valid MAVLink message on a link
becomes a peer of that link (:class:`ftsitl.node.Peers`: at most 8, forgotten after 10 s of
silence) and gets the telemetry too; the default remote gets it while it is not a peer.
Messages due together go out in as few datagrams as fit (:meth:`GcsLink.broadcast_msgs`, at
most :data:`BUNDLE_BYTES` each), as PX4's MAVLink module fills a datagram before it sends: the
FDD state's 11 NAMED_VALUE messages are one datagram, not 11 (a loopback ``sendto`` costs the
sender 30-45 us in this machine).
"""

from __future__ import annotations

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.datagram import new_parser, pack_next
from ftsitl.node import Peers, poller, send_to, udp_socket

GCS_BATCH = 64
"""Datagrams read from one link per drain, so a flood on one link cannot starve the rest."""
BUNDLE_BYTES = 1400
"""Largest datagram of several messages: under the 1,472 bytes of a UDP payload in one Ethernet
frame, so a bundle to another machine is not fragmented (one message alone may be longer)."""


class GcsLink:
    """``remote``: (host, port) that gets the telemetry before anyone is heard, or None."""

    def __init__(self, host: str, local_port: int, remote: tuple | None, sysid: int = 1, compid: int = 1):
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)   # this link's sequence
        self.sock = udp_socket(host, local_port)
        self.look = poller(self.sock)   # (fd, events) if a datagram is queued (ftsitl.node.poller)
        self.local = self.sock.getsockname()
        self.remote = remote
        self.peers = Peers()
        self.parser = new_parser()

    def targets(self) -> list:
        """Where telemetry goes: the default remote (unless heard as a peer), then the peers."""
        peers = list(self.peers)
        if self.remote is not None and self.remote not in self.peers:
            peers.insert(0, self.remote)
        return peers

    def recv(self):
        """(data, addr) of the next datagram; BlockingIOError when none is queued."""
        return self.sock.recvfrom(4096)

    def send(self, buf: bytes, addr) -> None:
        send_to(self.sock, buf, addr)   # telemetry and answers are best effort

    def send_msg(self, msg, addr) -> None:
        """Pack ``msg`` on this link's sequence and send it to ``addr``."""
        self.send(pack_next(msg, self.mav), addr)

    def broadcast(self, buf: bytes) -> None:
        for addr in self.targets():
            self.send(buf, addr)

    def broadcast_msg(self, msg) -> None:
        """Pack ``msg`` once on this link's sequence and send it to every target."""
        self.broadcast_msgs((msg,))

    def broadcast_msgs(self, msgs) -> None:
        """Pack ``msgs`` in order on this link's sequence and send them to every target, in as
        few datagrams of at most :data:`BUNDLE_BYTES` as they fit in."""
        bundles, cur = [], b""
        for msg in msgs:
            buf = pack_next(msg, self.mav)
            if cur and len(cur) + len(buf) > BUNDLE_BYTES:
                bundles.append(cur)
                cur = b""
            cur += buf
        if cur:
            bundles.append(cur)
        for addr in self.targets():
            for buf in bundles:
                self.send(buf, addr)

    def close(self) -> None:
        self.sock.close()
