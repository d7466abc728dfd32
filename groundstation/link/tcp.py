"""MAVLink over TCP for the ground-station link: ``tcp:HOST:PORT`` (we connect, as MAVProxy's
``--master tcp:``) and ``tcpin:HOST:PORT`` (we listen and take one connection at a time, as
MAVProxy's ``--out tcpin:``). pymavlink's ``mavutil`` spells them the same way.

The vehicle of this project serves UDP only, as PX4 SITL does (its MAVLink instances are
UDP; TCP 4560 is PX4's simulator port, not a ground-station one): a TCP URL reaches it
through a relay such as ``mavproxy.py --master udpin:0.0.0.0:14550 --out tcpin:0.0.0.0:5760``
(docs/ground-stations.md). Nothing listening is a :class:`~.errors.LinkError` that says so.

A TCP stream has no message boundaries: :class:`TcpTransport` hands the caller the bytes as
they come and the caller's parser keeps a frame cut in two (unlike a UDP datagram's).
Non-blocking after the connect (bounded by ``connect_timeout``); a send that cannot go out at
once, or to a peer that left, is lost like a UDP datagram, never an exception.
"""
from __future__ import annotations

import socket

from .errors import LinkError

CONNECT_TIMEOUT_S = 3.0
TCP_KINDS = ("tcp", "tcpin")
RECV_BYTES = 65536
_UDP_HINT = ("the vehicle serves MAVLink over UDP only (udpin:0.0.0.0:14550, or udpout:127.0.0.1:18570 "
             "as a peer); for TCP put a relay in between (docs/ground-stations.md)")


class TcpTransport:
    """One TCP connection, made (``tcp``) or taken (``tcpin``): see the module docstring."""

    def __init__(self, kind: str, host: str, port: int, url: str, connect_timeout: float = CONNECT_TIMEOUT_S):
        if kind not in TCP_KINDS:
            raise ValueError(f"not a TCP kind: {kind!r}")
        self.kind, self.url = kind, url
        self.peer: tuple[str, int] | None = None
        self._conn: socket.socket | None = None
        self._listen: socket.socket | None = None
        try:
            if kind == "tcp":
                self._conn = socket.create_connection((host, port), timeout=connect_timeout)
                self._conn.setblocking(False)
                self.peer = self._conn.getpeername()[:2]
            else:
                self._listen = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                self._listen.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                self._listen.bind((host, port))
                self._listen.listen(1)
                self._listen.setblocking(False)
        except ConnectionRefusedError:
            self.close()
            raise LinkError(f"cannot open {url}: connection refused, nothing listens at {host}:{port}; "
                            + _UDP_HINT) from None
        except (socket.timeout, TimeoutError):
            self.close()
            raise LinkError(f"cannot open {url}: no answer from {host}:{port} within {connect_timeout:g} s; "
                            + _UDP_HINT) from None
        except OSError as e:
            self.close()
            raise LinkError(f"cannot open {url}: {e.strerror or e}") from None

    @property
    def local_address(self) -> tuple[str, int]:
        sock = self._listen if self._listen is not None else self._conn
        return sock.getsockname()[:2] if sock is not None else ("", 0)

    @property
    def connected(self) -> bool:
        return self._conn is not None

    def sockets(self) -> list[socket.socket]:
        """What to select on for reading."""
        return [s for s in (self._listen, self._conn) if s is not None]

    def read(self, ready: list) -> list[tuple[bytes, tuple[str, int]]]:
        """The bytes waiting on the ``ready`` sockets, with the peer's address; a new
        connection on a ``tcpin`` listener replaces the one before (the latest client wins)."""
        out = []
        if self._listen is not None and self._listen in ready:
            try:
                conn, addr = self._listen.accept()
            except OSError:
                conn = None
            if conn is not None:
                self._drop()
                conn.setblocking(False)
                self._conn, self.peer = conn, addr[:2]
                return out                   # its bytes come at the next poll
        if self._conn is not None and self._conn in ready:
            try:
                data = self._conn.recv(RECV_BYTES)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:
                data = b""
            if data:
                out.append((data, self.peer))
            else:                            # the peer closed: a tcpin listener waits for the next
                self._drop()
        return out

    def send(self, buf: bytes) -> None:
        if self._conn is None:
            return
        try:
            self._conn.send(buf)
        except (BlockingIOError, InterruptedError):
            pass                             # the peer does not read: lost, as a datagram would be
        except OSError:
            self._drop()

    def _drop(self) -> None:
        if self._conn is not None:
            self._conn.close()
        self._conn = None

    def close(self) -> None:
        self._drop()
        if self._listen is not None:
            self._listen.close()
            self._listen = None


__all__ = ["CONNECT_TIMEOUT_S", "TCP_KINDS", "TcpTransport"]
