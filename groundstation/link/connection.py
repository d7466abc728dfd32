"""The ground station's MAVLink socket: datagrams in and out, bookkeeping, bounded waits.

:class:`Connection` opens a connection URL (:mod:`.urls`) as one UDP socket (or one TCP
connection, :mod:`.tcp`, whose byte stream is parsed across reads) and speaks
MAVLink 2, common dialect, as sysid 255 / compid 190 (MAV_COMP_ID_MISSIONPLANNER) by default,
sending a GCS HEARTBEAT at ``heartbeat_hz`` (1 Hz; 0 = none).

Nothing runs in the background: every wait is a loop of ``poll(timeout)`` calls with short
timeouts (select on the socket), which read whole datagrams, parse them, keep the link
statistics, remember where each source (sysid, compid) was heard from, collect STATUSTEXT,
record the .tlog (both directions, like MAVProxy; never SETUP_SIGNING, which carries the
key), call the listeners and send the heartbeat when due. Bad datagrams are counted
(``stats.bad``) and dropped.

Signing (``signing_key``, 32 bytes, e.g. :func:`ftsitl.mavlink.signing.passphrase_to_key`
of the passphrase, or :meth:`Connection.set_signing_key` later): every message we send is
signed (MAVLink 2 signing, link id 0, the signing clock kept up with the wall clock);
incoming messages are accepted signed or not (the vehicle is the one that enforces).

Where a message goes: to ``to`` when given (e.g. a plant's own port); else, for
``udpout``, to the URL's address; for ``udpin``, to where the vehicle's autopilot
(``target_system``, compid 1) was last heard from, and before it was heard, to every
address heard so far (nowhere before anything came). Over TCP: down the connection (``to``
does not apply), nowhere while a ``tcpin`` link has no client.
"""
from __future__ import annotations

import select
import socket
import struct
import time
from pathlib import Path
from typing import Callable, Sequence

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.datagram import (
    DROP_COUNTERS,
    holds_message,
    new_parser,
    pack_next,
    parse_datagram,
    parse_stream,
)
from ftsitl.mavlink.ports import AUTOPILOT_COMPID, GCS_COMPID, GCS_SYSID
from ftsitl.mavlink.signing import advance_timestamp, sign_outgoing, signing_timestamp, stop_signing
from ftsitl.mavlink.text import StatusText, StatusTextAssembler

from ..telemetry.tlog import TlogWriter
from .errors import LinkError, LinkTimeout
from .stats import SeqTracker
from .tcp import TCP_KINDS, TcpTransport
from .urls import DEFAULT_URL, parse_url

POLL_S = 0.02
RECEIVE_BUFFER_BYTES = 1 << 20   # telemetry of a fast lockstep run arrives in bursts
MAX_DATAGRAM = 65536
Address = tuple[str, int]


class Connection:
    """A GCS socket for one vehicle (see the module docstring).

    Args:
        url: ``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``udp:HOST:PORT``, ``tcp:HOST:PORT``
            or ``tcpin:HOST:PORT``.
        target_system: the vehicle's sysid; None = the first autopilot heard.
        heartbeat_hz: our GCS HEARTBEAT rate (0 = none).
        tlog: a path or TlogWriter: every packet in and out is recorded (flushed per packet).
        clock: monotonic clock (seconds) used for timeouts and statistics.
        signing_key: sign what we send with this 32-byte key (None: unsigned).
    """

    def __init__(self, url: str = DEFAULT_URL, *, source_system: int = GCS_SYSID,
                 source_component: int = GCS_COMPID, target_system: int | None = None,
                 heartbeat_hz: float = 1.0, tlog: str | Path | TlogWriter | None = None,
                 clock: Callable[[], float] = time.monotonic, signing_key: bytes | None = None):
        kind, host, port = parse_url(url)
        self.url = url
        self.own = (int(source_system), int(source_component))
        self.target_system = target_system
        self.heartbeat_period = 1.0 / heartbeat_hz if heartbeat_hz and heartbeat_hz > 0 else None
        self.clock = clock
        self._remote: Address | None = None
        self._tcp = TcpTransport(kind, host, port, url) if kind in TCP_KINDS else None
        self._sock = None if self._tcp is not None else socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if self._sock is not None:
                self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
                if kind == "udpin":
                    self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                    self._sock.bind((host, port))
                else:
                    self._remote = (socket.gethostbyname(host), port)
                self._sock.setblocking(False)
        except OSError as e:
            self._sock.close()
            raise LinkError(f"cannot open {url}: {e.strerror or e}") from None
        self.mav = new_parser(*self.own)   # packs our messages (own ids, one sequence) and parses
        self.mav.signing.allow_unsigned_callback = lambda mav, msg_id: True
        if signing_key is not None:
            self.set_signing_key(signing_key)
        self._drops = dict.fromkeys(DROP_COUNTERS, 0)
        self._owns_tlog = isinstance(tlog, (str, Path))
        self.tlog: TlogWriter | None = TlogWriter(tlog) if self._owns_tlog else tlog
        self.stats = SeqTracker()
        self.statustexts: list[StatusText] = []
        self._texts = StatusTextAssembler()
        self.heartbeats: dict[tuple[int, int], object] = {}   # last HEARTBEAT per source
        self.last: dict[str, object] = {}                     # last message per type (any source)
        self.addresses: dict[tuple[int, int], Address] = {}   # where each source was last heard from
        self._listeners: list[Callable] = []
        self._decode_only: frozenset | None = None
        self.skipped = 0   # datagrams dropped unread by decode_only
        self._next_hb = self.clock()
        self._closed = False
        if self.heartbeat_period is not None:
            self._send_heartbeat(self.clock())

    # ------------------------------------------------------------ basics
    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            if self._tcp is not None:
                self._tcp.close()
            else:
                self._sock.close()
        finally:
            if self.tlog is not None and self._owns_tlog:
                self.tlog.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def vehicle(self) -> tuple[int, int]:
        """(sysid, compid 1) of the vehicle's autopilot."""
        return (self.target_system or 1, AUTOPILOT_COMPID)

    @property
    def local_address(self) -> Address:
        """(host, port) our socket is bound to (useful with ``udpin:127.0.0.1:0``)."""
        if self._tcp is not None:
            return self._tcp.local_address
        return self._sock.getsockname()[:2]

    def add_listener(self, fn: Callable[[object], None]) -> Callable[[object], None]:
        """Call ``fn(msg)`` for every message received from now on; returns ``fn``."""
        self._listeners.append(fn)
        return fn

    def remove_listener(self, fn) -> None:
        if fn in self._listeners:
            self._listeners.remove(fn)

    def set_signing_key(self, key: bytes | None) -> None:
        """Sign what we send with ``key`` from now on (None: stop signing)."""
        if key is None:
            stop_signing(self.mav)
        else:
            sign_outgoing(self.mav, key, link_id=0)

    @property
    def signing(self) -> bool:
        return bool(self.mav.signing.sign_outgoing)

    # ------------------------------------------------------------ sending
    def destinations(self, to: Address | None = None) -> list[Address]:
        """Where :meth:`send` puts a message now (see the module docstring)."""
        if to is not None:
            return [to]
        if self._remote is not None:
            return [self._remote]
        vehicle = self.addresses.get(self.vehicle) if self.target_system is not None else None
        if vehicle is not None:
            return [vehicle]
        return list(dict.fromkeys(self.addresses.values()))

    def send(self, msg, to: Address | None = None) -> None:
        """Pack (our sysid/compid, next sequence number) and send one message; a socket error
        (a peer gone, a full buffer) loses the message, nothing else."""
        if self.signing:   # the signing clock never lags the wall clock (a new stream's window)
            advance_timestamp(self.mav, signing_timestamp())
        try:
            buf = pack_next(msg, self.mav)
        except (struct.error, OverflowError, ValueError) as e:
            raise LinkError(f"cannot encode {msg.get_type()}: a field is out of its MAVLink range "
                            f"({e})") from None
        if self._tcp is not None:
            self._tcp.send(buf)
        for addr in self.destinations(to) if self._tcp is None else ():
            try:
                self._sock.sendto(buf, addr)
            except OSError:
                pass
        if self.tlog is not None and msg.id != mavlink2.MAVLINK_MSG_ID_SETUP_SIGNING:
            self.tlog.write(int(time.time() * 1e6), buf)

    def _send_heartbeat(self, now: float) -> None:
        """Send our HEARTBEAT; the next is due a period after this one was (a period from now
        when we are later than that: no burst after a long wait)."""
        self._next_hb += self.heartbeat_period
        if self._next_hb <= now:
            self._next_hb = now + self.heartbeat_period
        self.send(self.mav.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID,
                                            0, 0, mavlink2.MAV_STATE_ACTIVE))

    # ------------------------------------------------------------ receiving
    def decode_only(self, msg_ids) -> None:
        """From now on decode only the UDP datagrams that hold a frame of one of ``msg_ids``
        (message ids; None: every datagram, the default). The others are counted in
        :attr:`skipped` and dropped unread (not in :attr:`stats`, the tlog or the listeners).
        For a monitor of a few message types at a fleet's rates: 8 vehicles send about 1,400
        messages/s, and decoding all of them in pymavlink takes a tenth of a core."""
        self._decode_only = None if msg_ids is None else frozenset(int(i) for i in msg_ids)

    def poll(self, timeout: float = 0.0) -> list:
        """Wait up to ``timeout`` s for data, then read every datagram already queued.

        Returns the messages received (bad frames excluded), after bookkeeping and listeners.
        Sends our heartbeat when it is due.
        """
        now = self.clock()
        if self.heartbeat_period is not None and now >= self._next_hb:
            self._send_heartbeat(now)
        wait = max(0.0, timeout)
        if self.heartbeat_period is not None:
            wait = min(wait, max(0.0, self._next_hb - now))
        socks = self._tcp.sockets() if self._tcp is not None else [self._sock]
        try:
            ready, _, _ = select.select(socks, [], [], wait) if socks else ([], [], [])
        except InterruptedError:
            ready = []
        out: list = []
        if not ready:
            if not socks and wait > 0:
                time.sleep(wait)                 # a tcpin link without its client (closed on our side)
            return out
        if self._tcp is not None:
            for data, addr in self._tcp.read(ready):
                out.extend(self._on_bytes(data, addr, stream=True))
            return out
        for _ in range(256):
            try:
                data, addr = self._sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:   # an ICMP error of an earlier send: the next datagram may be fine
                continue
            if self._decode_only is not None and not holds_message(data, self._decode_only):
                self.skipped += 1
                continue
            out.extend(self._on_bytes(data, addr))
        return out

    def _on_bytes(self, data: bytes, addr: Address, stream: bool = False) -> list:
        """Parse a datagram (a frame cut short is dropped) or, with ``stream``, the next bytes of
        a TCP stream (a frame cut short waits for the rest); then the bookkeeping."""
        before = sum(self._drops.values())
        msgs = parse_stream(self.mav, data, self._drops) if stream else parse_datagram(self.mav, data,
                                                                                         self._drops)
        self.stats.bad += sum(self._drops.values()) - before
        now = self.clock()
        stamp = int(time.time() * 1e6)
        for m in msgs:
            src = (m.get_srcSystem(), m.get_srcComponent())
            self.stats.add(src, m.get_seq(), now)
            self.addresses[src] = addr
            if self.tlog is not None:
                buf = m.get_msgbuf()
                if buf:
                    try:
                        self.tlog.write(stamp, buf)
                    except ValueError:
                        pass
            self._received(m, src, now)
            for fn in list(self._listeners):
                fn(m)
        return msgs

    def _received(self, m, src: tuple[int, int], now: float) -> None:
        """Bookkeeping of one message before the listeners see it (extended by the Link)."""
        mtype = m.get_type()
        self.last[mtype] = m
        if mtype == "HEARTBEAT":
            self.heartbeats[src] = m
        elif mtype == "STATUSTEXT":
            st = self._texts.add(m, src, now)
            if st is not None:
                self.statustexts.append(st)

    # ------------------------------------------------------------ bounded waits
    def wait_for(self, match: str | Sequence[str] | Callable[[object], bool], timeout: float,
                 *, what: str | None = None, raise_on_timeout: bool = True):
        """Poll until a message satisfies ``match`` (a type name, a list of them, or a
        predicate); returns it, or raises LinkTimeout (None with raise_on_timeout=False)."""
        if isinstance(match, str):
            types = {match}
            pred = lambda m: m.get_type() in types  # noqa: E731
        elif callable(match):
            pred = match
        else:
            types = set(match)
            pred = lambda m: m.get_type() in types  # noqa: E731
        end = self.clock() + timeout
        while True:
            for m in self.poll(min(POLL_S * 5, max(0.0, end - self.clock()))):
                if pred(m):
                    return m
            if self.clock() >= end:
                if raise_on_timeout:
                    raise LinkTimeout(f"{what or match!s}: nothing from {self.url} within {timeout:g} s")
                return None

    def spin(self, duration: float) -> None:
        """Keep the link alive (receive, heartbeat) for ``duration`` seconds."""
        end = self.clock() + duration
        while self.clock() < end:
            self.poll(min(POLL_S * 5, max(0.0, end - self.clock())))

    def wait_heartbeat(self, timeout: float = 5.0, component: int = AUTOPILOT_COMPID):
        """The first HEARTBEAT of the vehicle's ``component`` (of ``target_system`` if set,
        and not from another GCS); sets ``target_system``. Raises LinkTimeout naming the URL."""
        def is_vehicle(m):
            if m.get_type() != "HEARTBEAT" or m.get_srcComponent() != component:
                return False
            if self.target_system is not None and m.get_srcSystem() != self.target_system:
                return False
            return m.type != mavlink2.MAV_TYPE_GCS
        hb = self.wait_for(is_vehicle, timeout, raise_on_timeout=False)
        if hb is None:
            raise LinkTimeout(f"no heartbeat from {self.url} within {timeout:g} s")
        if self.target_system is None:
            self.target_system = hb.get_srcSystem()
        return hb

    def heartbeat_of(self, component: int = AUTOPILOT_COMPID):
        """The last HEARTBEAT of the vehicle's component (None before one came)."""
        return self.heartbeats.get((self.target_system or 1, component))

    def wait_statustext(self, match: Callable[[StatusText], bool], timeout: float,
                        since: float | None = None) -> StatusText | None:
        """The latest whole STATUSTEXT received at or after ``since`` (link clock, s; default
        now) that satisfies ``match``, waiting up to ``timeout`` s for one; None if none came."""
        t0 = self.clock() if since is None else since
        end = self.clock() + timeout
        while True:
            for st in reversed(self.statustexts):
                if st.time < t0:
                    break
                if match(st):
                    return st
            if self.clock() >= end:
                return None
            self.poll(min(POLL_S, max(0.0, end - self.clock())))
