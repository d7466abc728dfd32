"""What the two node processes (autopilot and plant) share below MAVLink: UDP sockets, the
table of peers heard on a socket, the per-sender budget that bounds what one sender may make
a node do, and the counters line printed when a node stops.

No MAVLink and no physics here: the nodes pack and parse their own messages
(:mod:`ftsitl.mavlink`); this module only moves bytes and keeps wall times (monotonic s).
"""

from __future__ import annotations

import errno
import json
import select
import socket
import time
from contextlib import contextmanager

PEER_TTL_S = 10.0
"""A peer silent for longer than this (wall s) is forgotten (at the next :meth:`Peers.expire`)."""
MAX_PEERS = 8
"""At most this many peers per socket (see :class:`Peers` for who gets a place when it is full)."""


class PortInUse(OSError):
    """A UDP port another process holds (EADDRINUSE); the message names it: ``udp HOST:PORT
    is in use``. A node exits with :data:`EXIT_PORT_IN_USE` on it (:func:`ftsitl.cli.serve`)."""


EXIT_PORT_IN_USE = 3
"""Exit status of a node that could not bind one of its ports (``groundstation sitl`` does not
start it again: a second start would find the port taken all the same)."""


def udp_socket(host: str, port: int, rcvbuf: int = 0) -> socket.socket:
    """A non-blocking UDP socket bound to (host, port) (port 0: any free one); ``rcvbuf`` > 0
    asks for that receive buffer (bytes) first. :class:`PortInUse` when another process holds
    the port."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        if rcvbuf > 0:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        sock.bind((host, port))
        sock.setblocking(False)
    except OSError as e:
        sock.close()
        if e.errno == errno.EADDRINUSE:
            raise PortInUse(e.errno, f"udp {host}:{port} is in use") from None
        raise
    return sock


def poller(*socks: socket.socket):
    """The ``poll(timeout_ms)`` of a ``select.poll`` watching ``socks`` for a datagram: it
    returns the (fd, events) of those with one queued, waiting up to ``timeout_ms`` (0: only a
    look; a wait is rounded up to whole milliseconds, so pacing waits stay with ``select``).

    A look costs less than a non-blocking ``recvfrom`` that finds nothing, which raises a
    BlockingIOError built with its strerror text: 1.0 against 2.3 us here, hot (round 11).
    The node loops look before they read."""
    p = select.poll()
    for s in socks:
        p.register(s, select.POLLIN)
    return p.poll


def wait_ms(timeout_s: float) -> float:
    """A wait of ``timeout_s`` seconds as :func:`poller`'s ``timeout_ms`` (never negative)."""
    return timeout_s * 1000.0 if timeout_s > 0.0 else 0.0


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
    the table change) while it iterates.

    A peer is *trusted* once the node says so (it sent an authorised request, not just a
    heartbeat) and stays so until it expires. A full table keeps its peers against untrusted
    newcomers: they are refused (``refused`` counts them). A trusted newcomer replaces the
    longest silent untrusted peer, or if all are trusted the longest silent one (a ground
    station's command-line tool that came and went). So a crowd of strangers heartbeating
    fast can neither push out a ground station nor churn the table; a silent peer leaves
    after ``ttl_s``."""

    def __init__(self, max_peers: int = MAX_PEERS, ttl_s: float = PEER_TTL_S):
        self.max_peers = int(max_peers)
        self.ttl_s = float(ttl_s)
        self._seen: dict = {}
        self._trusted: set = set()
        self.refused = 0

    def heard(self, addr, now: float, trusted: bool = False) -> bool:
        """``addr`` sent something at ``now``; returns whether it is (now) a peer."""
        seen = self._seen
        if trusted:
            self._trusted.add(addr)
        if addr in seen or len(seen) < self.max_peers:
            seen[addr] = now
            return True
        pool = []
        if addr in self._trusted:      # the longest silent untrusted peer, else the longest silent one
            pool = [a for a in seen if a not in self._trusted] or list(seen)
        if not pool:
            self.refused += 1
            return False
        self._drop(min(pool, key=seen.get))
        seen[addr] = now
        return True

    def trusted(self, addr) -> bool:
        return addr in self._trusted

    def _drop(self, addr) -> None:
        del self._seen[addr]
        self._trusted.discard(addr)

    def expire(self, now: float) -> None:
        """Forget the peers not heard for more than ``ttl_s`` before ``now``."""
        for addr, seen in list(self._seen.items()):
            if now - seen > self.ttl_s:
                self._drop(addr)
        self._trusted &= set(self._seen)

    def __iter__(self):
        return iter(list(self._seen))

    def __len__(self) -> int:
        return len(self._seen)

    def __contains__(self, addr) -> bool:
        return addr in self._seen


class Budget:
    """Per-sender token buckets (pure; ``now`` in wall s): each sender (any hashable, e.g. a
    UDP address) may spend ``rate`` units per second, in bursts of up to ``burst``; the
    caller decides what a message costs (roughly the work it makes). At most ``max_senders``
    buckets are kept: a new sender beyond that replaces the one idle longest (whose bucket
    would be full again anyway)."""

    def __init__(self, rate: float, burst: float, max_senders: int = 256):
        self.rate = float(rate)
        self.burst = float(burst)
        self.max_senders = int(max_senders)
        self._buckets: dict = {}      # sender -> [tokens, wall time of the last update]
        self.refused = 0

    def spend(self, sender, cost: float, now: float) -> bool:
        """Take ``cost`` from ``sender``'s bucket; False (nothing taken) when it has too little."""
        b = self._buckets.get(sender)
        if b is None:
            if len(self._buckets) >= self.max_senders:
                del self._buckets[min(self._buckets, key=lambda k: self._buckets[k][1])]
            b = self._buckets[sender] = [self.burst, now]
        else:
            b[0] = min(self.burst, b[0] + (now - b[1]) * self.rate)
            b[1] = now
        if b[0] < cost:
            self.refused += 1
            return False
        b[0] -= cost
        return True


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
