"""What the two node processes (autopilot and plant) share below MAVLink: UDP sockets, the
table of peers heard on a socket, and the counters line printed when a node stops.

No MAVLink and no physics here: the nodes pack and parse their own messages
(:mod:`ftsitl.mavlink`); this module only moves bytes and keeps wall times (monotonic s).
"""

from __future__ import annotations

import json
import socket
import time
from contextlib import contextmanager

PEER_TTL_S = 10.0
"""A peer silent for longer than this (wall s) is forgotten (at the next :meth:`Peers.expire`)."""
MAX_PEERS = 8
"""At most this many peers per socket; a new one beyond it replaces the longest silent."""


def udp_socket(host: str, port: int, rcvbuf: int = 0) -> socket.socket:
    """A non-blocking UDP socket bound to (host, port) (port 0: any free one); ``rcvbuf`` > 0
    asks for that receive buffer (bytes) first."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        if rcvbuf > 0:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        sock.bind((host, port))
        sock.setblocking(False)
    except OSError:
        sock.close()
        raise
    return sock


def send_to(sock: socket.socket, buf, addr) -> None:
    """Best-effort ``sendto``: nobody listening (ICMP refused) or a full buffer is not an
    error for telemetry, heartbeats or answers (the peer asks again)."""
    try:
        sock.sendto(buf, addr)
    except OSError:
        pass


class Peers:
    """The addresses heard on one socket, in the order first heard, with the wall time each
    was last heard (monotonic s). Iterating gives a snapshot list, so a caller may send (and
    the table change) while it iterates."""

    def __init__(self, max_peers: int = MAX_PEERS, ttl_s: float = PEER_TTL_S):
        self.max_peers = int(max_peers)
        self.ttl_s = float(ttl_s)
        self._seen: dict = {}

    def heard(self, addr, now: float) -> None:
        """``addr`` sent something at ``now``; beyond ``max_peers`` the longest silent goes."""
        seen = self._seen
        seen[addr] = now
        if len(seen) > self.max_peers:
            del seen[min(seen, key=seen.get)]

    def expire(self, now: float) -> None:
        """Forget the peers not heard for more than ``ttl_s`` before ``now``."""
        for addr, seen in list(self._seen.items()):
            if now - seen > self.ttl_s:
                del self._seen[addr]

    def __iter__(self):
        return iter(list(self._seen))

    def __len__(self) -> int:
        return len(self._seen)

    def __contains__(self, addr) -> bool:
        return addr in self._seen


@contextmanager
def run_report(key: str, stats: dict, log):
    """Around a node's loop: on the way out (also by an exception) set ``stats["wall_s"]``
    (wall seconds inside) and print ``{key: stats}`` as one JSON line on ``log``."""
    t0 = time.monotonic()
    try:
        yield stats
    finally:
        stats["wall_s"] = round(time.monotonic() - t0, 3)
        print(json.dumps({key: stats}), file=log, flush=True)
