"""A ground-station MAVLink link: one vehicle over a pymavlink ``mavutil`` connection URL.

``Link(url)`` opens ``udpin:HOST:PORT`` (listen; the vehicle streams to us, like
QGroundControl on 14550), ``udpout:HOST:PORT`` (we send first) or ``udp:HOST:PORT``
(mavutil's alias of udpin). MAVLink 2, common dialect. We are sysid 255, compid 190
(MAV_COMP_ID_MISSIONPLANNER) and send a GCS HEARTBEAT at ``heartbeat_hz`` (1 Hz).

Nothing here runs in the background: every wait is a loop of ``poll(timeout)`` calls
with short timeouts (select on the socket), which read whole datagrams, parse them with
``parse_buffer``, keep the link statistics, collect STATUSTEXT, record the .tlog (both
directions, like MAVProxy), call the listeners and send the heartbeat when due.

What it does, and how it reports failure (every error is a ``LinkError`` with a one-line
``str()``):

* ``wait_heartbeat()``: the vehicle's HEARTBEAT (compid 1 by default) or ``LinkTimeout``
  ("no heartbeat from udpin:0.0.0.0:14550 within 5 s").
* ``command_long()`` / ``command_int()``: COMMAND_LONG / COMMAND_INT answered by a
  matching COMMAND_ACK (same command, from the addressed component, to us or to 0).
  Like MAVSDK: 0.5 s per try, 4 tries (the same message is re-sent, ``confirmation``
  stays 0); IN_PROGRESS stops the re-sending and waits (tries left x 0.5 s) for the final
  answer. ``CommandDenied`` (with the vehicle's STATUSTEXT reason when one came),
  ``CommandUnsupported``, ``CommandFailed`` (FAILED, TEMPORARILY_REJECTED, CANCELLED) and
  ``CommandTimeout`` (a ``LinkTimeout``).
* ``param_get`` / ``param_set`` / ``param_list``: PARAM_REQUEST_READ / PARAM_SET /
  PARAM_REQUEST_LIST with PX4's bytewise encoding of integers (the int's four bytes in the
  float field) for PX4 and generic autopilots. ``param_set`` checks the PARAM_VALUE echo:
  a different value in force is ``ParamRejected`` (with the vehicle's reason);
  ``ParamNotFound`` when the component never answers for that name.
* ``mission_upload`` / ``mission_download`` / ``mission_clear``: drive
  :class:`groundstation.mission.client.MissionClient`; ``MissionError`` on failure.
"""

from __future__ import annotations

import math
import re
import select
import struct
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Sequence

from pymavlink import mavutil

from ftsitl.mavlink import mavlink2  # before mavutil: it sets MAVLink 2
from ftsitl.mavlink.mission import MissionItem
from ftsitl.mavlink.modes import (  # noqa: F401
    MODE_ALIASES,
    PX4_MODES,
    UnknownMode,
    heartbeat_mode,
    is_armed,
    px4_mode_name,
)
from ftsitl.mavlink.modes import px4_mode as _px4_mode
from ftsitl.mavlink.params import INT_PARAM_TYPES as _INT_PARAM_TYPES  # noqa: F401
from ftsitl.mavlink.params import param_decode, param_encode, uses_bytewise  # noqa: F401
from ftsitl.mavlink.ports import AUTOPILOT_COMPID, GCS_COMPID, GCS_SYSID
from ftsitl.mavlink.text import StatusText, StatusTextAssembler  # noqa: F401
from ftsitl.mavlink.text import c_string as param_name  # noqa: F401

from .mission.client import MissionClient, MissionOutcome
from .telemetry.tlog import TlogWriter

DEFAULT_URL = "udpin:0.0.0.0:14550"
COMMAND_TIMEOUT_S = 0.5
COMMAND_TRIES = 4
PARAM_TIMEOUT_S = 0.5
PARAM_TRIES = 4
REASON_WAIT_S = 0.3  # after a refusal, how long to wait for the STATUSTEXT saying why
POLL_S = 0.02
RATE_WINDOW_S = 2.0
_URL_KINDS = ("udpin", "udpout", "udp")

_DENIED_PREFIX = re.compile(r"^Command \d+ denied:\s*")
RESULT_NAMES = {v: e.name.replace("MAV_RESULT_", "") for v, e in mavlink2.enums["MAV_RESULT"].items()
                if not e.name.endswith("ENUM_END")}

# ---------------------------------------------------------------------------- errors
class LinkError(Exception):
    """Base of every error of this module; ``str()`` is one line for the user."""


class LinkTimeout(LinkError):
    """Nothing (or not the awaited answer) came in time."""


class CommandError(LinkError):
    """A command was answered with a result other than ACCEPTED (or not at all).

    Attributes: ``command`` (MAV_CMD id), ``result`` (MAV_RESULT or None on timeout),
    ``reason`` (the vehicle's STATUSTEXT, or None), ``cmd_result`` (the CommandResult).
    """

    def __init__(self, message: str, result: "CommandResult"):
        super().__init__(message)
        self.cmd_result = result
        self.command = result.command
        self.result = result.result
        self.reason = result.reason


class CommandDenied(CommandError):
    """MAV_RESULT_DENIED: the vehicle refused the command in its present state."""


class CommandUnsupported(CommandError):
    """MAV_RESULT_UNSUPPORTED: the vehicle does not know the command (or these params)."""


class CommandFailed(CommandError):
    """MAV_RESULT_FAILED, TEMPORARILY_REJECTED or CANCELLED."""


class CommandTimeout(LinkTimeout, CommandError):
    """No COMMAND_ACK after every try."""


class ParamError(LinkError):
    """Parameter protocol failure."""


class ParamNotFound(ParamError, LinkTimeout):
    """The component never answered for that parameter name."""


class ParamRejected(ParamError):
    """PARAM_SET answered with another value in force (the vehicle refused ours)."""

    def __init__(self, message: str, value: "ParamValue", reason: str | None):
        super().__init__(message)
        self.value = value
        self.reason = reason


class MissionError(LinkError):
    """A mission upload/download/clear did not succeed; ``outcome`` says how it ended."""

    def __init__(self, message: str, outcome: MissionOutcome):
        super().__init__(message)
        self.outcome = outcome


# ---------------------------------------------------------------------------- values
@dataclass(frozen=True)
class CommandResult:
    """The end of one command transaction."""

    command: int
    result: int | None  # MAV_RESULT, None = no answer
    tries: int
    elapsed_s: float
    progress: int = 0
    result_param2: int = 0
    reason: str | None = None  # STATUSTEXT from the vehicle around a refusal
    target: tuple[int, int] = (1, 1)

    @property
    def ok(self) -> bool:
        return self.result == mavlink2.MAV_RESULT_ACCEPTED

    @property
    def result_name(self) -> str:
        return "TIMEOUT" if self.result is None else RESULT_NAMES.get(self.result, str(self.result))


@dataclass(frozen=True)
class ParamValue:
    """A PARAM_VALUE as a number: ``value`` is an int for integer types (decoded bytewise
    or by cast as the component encodes them), a float otherwise."""

    name: str
    value: float | int
    type: int
    index: int
    count: int
    component: int

    @property
    def type_name(self) -> str:
        e = mavlink2.enums["MAV_PARAM_TYPE"].get(self.type)
        return e.name.replace("MAV_PARAM_TYPE_", "") if e else str(self.type)


# ---------------------------------------------------------------------------- pure helpers
def check_url(url: str) -> str:
    """Validate a connection URL ``udpin:HOST:PORT`` / ``udpout:...`` / ``udp:...``;
    returns it unchanged or raises LinkError saying what is wrong."""
    kind, sep, rest = url.partition(":")
    host, sep2, port = rest.rpartition(":")
    if not sep or kind not in _URL_KINDS or not sep2 or not host:
        raise LinkError(f"bad connection URL {url!r}: expected udpin:HOST:PORT, udpout:HOST:PORT "
                        "or udp:HOST:PORT (e.g. udpin:0.0.0.0:14550)")
    try:
        p = int(port)
    except ValueError:
        raise LinkError(f"bad connection URL {url!r}: port {port!r} is not a number") from None
    if not (0 < p < 65536 or (p == 0 and kind != "udpout")):
        raise LinkError(f"bad connection URL {url!r}: port {p} out of range")
    return url


def px4_mode(name: str) -> tuple[int, int]:
    """(main, sub) of a PX4 mode name (case-insensitive; HOLD, MISSION, RTL ... accepted).
    Raises LinkError listing the names for an unknown one."""
    try:
        return _px4_mode(name)
    except UnknownMode as e:
        raise LinkError(str(e)) from None


class SeqTracker:
    """Per-source (sysid, compid) message counts, sequence gaps and a recent rate."""

    def __init__(self, window_s: float = RATE_WINDOW_S):
        self.window_s = window_s
        self.sources: dict[tuple[int, int], dict] = {}
        self._times: deque = deque()
        self.total = 0
        self.bad = 0

    def add(self, src: tuple[int, int], seq: int, now: float) -> int:
        """Count one message; returns the gap before it (messages lost, 0 normally)."""
        s = self.sources.get(src)
        gap = 0
        if s is None:
            s = self.sources[src] = dict(received=0, lost=0, last_seq=seq)
        else:
            gap = (seq - s["last_seq"] - 1) & 0xFF
            s["lost"] += gap
            s["last_seq"] = seq
        s["received"] += 1
        self.total += 1
        self._times.append(now)
        self._trim(now)
        return gap

    def _trim(self, now: float) -> None:
        while self._times and self._times[0] < now - self.window_s:
            self._times.popleft()

    def rate(self, now: float) -> float:
        """Messages per second over the last ``window_s``."""
        self._trim(now)
        return len(self._times) / self.window_s

    def loss(self, src: tuple[int, int] | None = None) -> float:
        """Fraction lost (sequence gaps / (received + gaps)) for one source or all."""
        items = [self.sources[src]] if src is not None and src in self.sources else (
            [] if src is not None else list(self.sources.values()))
        rx = sum(s["received"] for s in items)
        lost = sum(s["lost"] for s in items)
        return lost / (rx + lost) if rx + lost else 0.0


class CommandTransaction:
    """One command's send / re-send / answer logic, without socket or clock (MAVSDK's rules).

    ``start(now)`` and ``tick(now)`` return the message to (re)send or None; ``on_ack(ack,
    src, now)`` takes a COMMAND_ACK and returns True when it ends the transaction. ``done``,
    ``result`` (MAV_RESULT or None on timeout) and ``tries`` tell the end.
    """

    def __init__(self, msg, *, target: tuple[int, int], own: tuple[int, int],
                 timeout_s: float = COMMAND_TIMEOUT_S, tries: int = COMMAND_TRIES):
        self.msg = msg
        self.command = msg.command
        self.target = target
        self.own = own
        self.timeout_s = timeout_s
        self.max_tries = max(1, int(tries))
        self.tries = 0
        self.done = False
        self.result: int | None = None
        self.progress = 0
        self.result_param2 = 0
        self.in_progress = False
        self.deadline = 0.0
        self.started = 0.0

    def start(self, now: float):
        self.started = now
        self.tries = 1
        self.deadline = now + self.timeout_s
        return self.msg

    def matches(self, ack, src: tuple[int, int]) -> bool:
        if ack.command != self.command:
            return False
        ts, tc = self.target
        if (ts != 0 and src[0] != ts) or (tc != 0 and src[1] != tc):
            return False
        to_sys = getattr(ack, "target_system", 0)
        to_comp = getattr(ack, "target_component", 0)
        return to_sys in (0, self.own[0]) and to_comp in (0, self.own[1])

    def on_ack(self, ack, src: tuple[int, int], now: float) -> bool:
        if self.done or not self.matches(ack, src):
            return False
        self.progress = getattr(ack, "progress", 0)
        self.result_param2 = getattr(ack, "result_param2", 0)
        if ack.result == mavlink2.MAV_RESULT_IN_PROGRESS:
            # The command arrived: stop re-sending, wait as long as the tries left would take.
            self.in_progress = True
            self.deadline = now + max(1, self.max_tries - self.tries) * self.timeout_s
            return False
        self.result = ack.result
        self.done = True
        return True

    def tick(self, now: float):
        if self.done or now < self.deadline:
            return None
        if self.in_progress or self.tries >= self.max_tries:
            self.done = True
            self.result = None
            return None
        self.tries += 1
        self.deadline = now + self.timeout_s
        return self.msg


# ---------------------------------------------------------------------------- the link
class Link:
    """A GCS connection to one vehicle (see the module docstring).

    Args:
        url: ``udpin:HOST:PORT``, ``udpout:HOST:PORT`` or ``udp:HOST:PORT``.
        target_system: the vehicle's sysid; None = the first autopilot heard.
        heartbeat_hz: our GCS HEARTBEAT rate (0 = none).
        tlog: a path or TlogWriter: every packet in and out is recorded (flushed per packet).
        clock: monotonic clock (seconds) used for timeouts and statistics.
    """

    def __init__(self, url: str = DEFAULT_URL, *, source_system: int = GCS_SYSID,
                 source_component: int = GCS_COMPID, target_system: int | None = None,
                 heartbeat_hz: float = 1.0, tlog: str | Path | TlogWriter | None = None,
                 clock: Callable[[], float] = time.monotonic):
        self.url = check_url(url)
        self.own = (int(source_system), int(source_component))
        self.target_system = target_system
        self.heartbeat_period = 1.0 / heartbeat_hz if heartbeat_hz and heartbeat_hz > 0 else None
        self.clock = clock
        # mavutil switches its module-wide dialect to the one asked for; put it back after, so
        # other mavutil users in the process keep theirs (this link parses with its own ``mav``).
        prev = (mavutil.mavlink, mavutil.current_dialect)
        try:
            self.conn = mavutil.mavlink_connection(url, source_system=self.own[0],
                                                   source_component=self.own[1], dialect="common")
        except OSError as e:
            raise LinkError(f"cannot open {url}: {e.strerror or e}") from None
        finally:
            mavutil.mavlink, mavutil.current_dialect = prev
        self.mav = self.conn.mav
        self.mav.robust_parsing = True
        self._sock = self.conn.port
        self._owns_tlog = isinstance(tlog, (str, Path))
        self.tlog: TlogWriter | None = TlogWriter(tlog) if self._owns_tlog else tlog
        self.stats = SeqTracker()
        self.statustexts: list[StatusText] = []
        self._texts = StatusTextAssembler()
        self.heartbeats: dict[tuple[int, int], object] = {}   # last HEARTBEAT per source
        self.last: dict[str, object] = {}                     # last message per type (any source)
        self._listeners: list[Callable] = []
        self._next_hb = self.clock()
        self._params: dict[int, dict[str, ParamValue]] = {}
        self._closed = False
        self._send_heartbeat(self.clock())

    # ------------------------------------------------------------ basics
    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self.conn.close()
        finally:
            if self.tlog is not None and self._owns_tlog:
                self.tlog.close()

    def __enter__(self) -> "Link":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def vehicle(self) -> tuple[int, int]:
        """(sysid, compid 1) of the vehicle's autopilot."""
        return (self.target_system or 1, AUTOPILOT_COMPID)

    @property
    def local_address(self) -> tuple[str, int]:
        """(host, port) our socket is bound to (useful with ``udpin:127.0.0.1:0``)."""
        return self._sock.getsockname()[:2]

    def add_listener(self, fn: Callable[[object], None]) -> Callable[[object], None]:
        """Call ``fn(msg)`` for every message received from now on; returns ``fn``."""
        self._listeners.append(fn)
        return fn

    def remove_listener(self, fn) -> None:
        if fn in self._listeners:
            self._listeners.remove(fn)

    def send(self, msg) -> None:
        """Pack (our sysid/compid, next sequence number) and send one message."""
        self.mav.send(msg)
        if self.tlog is not None:
            buf = msg.get_msgbuf()
            if buf:
                self.tlog.write(int(time.time() * 1e6), buf)

    # ------------------------------------------------------------ receiving
    def poll(self, timeout: float = 0.0) -> list:
        """Wait up to ``timeout`` s for data, then read every datagram already queued.

        Returns the messages received (BAD_DATA excluded), after bookkeeping and listeners.
        Sends our heartbeat when it is due.
        """
        now = self.clock()
        if self.heartbeat_period is not None and now >= self._next_hb:
            self._send_heartbeat(now)
        wait = max(0.0, timeout)
        if self.heartbeat_period is not None:
            wait = min(wait, max(0.0, self._next_hb - now))
        try:
            ready, _, _ = select.select([self._sock], [], [], wait)
        except InterruptedError:
            ready = []
        out: list = []
        if not ready:
            return out
        for _ in range(256):
            data = self.conn.recv()
            if not data:
                break
            out.extend(self._on_datagram(data))
        return out

    def _on_datagram(self, data: bytes) -> list:
        try:
            msgs = self.mav.parse_buffer(data) or []
        except Exception:  # pymavlink raises several types on garbage
            self.stats.bad += 1
            msgs = []
        if self.mav.buf_len():  # a partial frame cannot continue in the next datagram
            self.stats.bad += 1
            self.mav.buf = bytearray()
            self.mav.buf_index = 0
            self.mav.expected_length = mavlink2.HEADER_LEN_V1 + 2
        now = self.clock()
        stamp = int(time.time() * 1e6)
        good = []
        for m in msgs:
            mtype = m.get_type()
            if mtype == "BAD_DATA":
                self.stats.bad += 1
                continue
            good.append(m)
            src = (m.get_srcSystem(), m.get_srcComponent())
            self.stats.add(src, m.get_seq(), now)
            if self.tlog is not None:
                buf = m.get_msgbuf()
                if buf:
                    try:
                        self.tlog.write(stamp, buf)
                    except ValueError:
                        pass
            self.last[mtype] = m
            if mtype == "HEARTBEAT":
                self.heartbeats[src] = m
            elif mtype == "STATUSTEXT":
                st = self._texts.add(m, src, now)
                if st is not None:
                    self.statustexts.append(st)
            elif mtype == "PARAM_VALUE":
                self._remember_param(m, src)
            for fn in list(self._listeners):
                fn(m)
        return good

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

    def _send_heartbeat(self, now: float) -> None:
        if self.heartbeat_period is not None:
            self._next_hb = max(self._next_hb + self.heartbeat_period, now)
        try:
            self.send(self.mav.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID,
                                                0, 0, mavlink2.MAV_STATE_ACTIVE))
        except OSError:
            pass

    def _texts_since(self, t0: float, src: tuple[int, int],
                     max_severity: int = mavlink2.MAV_SEVERITY_WARNING) -> list[StatusText]:
        return [s for s in self.statustexts if s.time >= t0 and s.sysid == src[0]
                and (src[1] == 0 or s.compid == src[1]) and s.severity <= max_severity]

    def _reason(self, t0: float, src: tuple[int, int], wait: float = REASON_WAIT_S) -> str | None:
        """The vehicle's last warning-or-worse STATUSTEXT since ``t0`` (waiting up to
        ``wait`` s for one): the reason for a refusal."""
        end = self.clock() + wait
        while True:
            texts = self._texts_since(t0, src)
            if texts:
                return _DENIED_PREFIX.sub("", texts[-1].text) or texts[-1].text
            if self.clock() >= end:
                return None
            self.poll(min(POLL_S, max(0.0, end - self.clock())))

    # ------------------------------------------------------------ commands
    def command_long(self, command: int, params: Sequence[float] = (), *,
                     target_component: int = AUTOPILOT_COMPID, timeout: float = COMMAND_TIMEOUT_S,
                     tries: int = COMMAND_TRIES, check: bool = True) -> CommandResult:
        """Send COMMAND_LONG (params padded with 0 to 7) and wait for its COMMAND_ACK.

        With ``check`` (default) anything but ACCEPTED raises the matching CommandError.
        """
        p = [float(v) for v in params]
        if len(p) > 7:
            raise ValueError("COMMAND_LONG has 7 params")
        p += [0.0] * (7 - len(p))
        ts = self.target_system or 1
        msg = self.mav.command_long_encode(ts, target_component, command, 0, *p)
        return self._transact(msg, (ts, target_component), timeout, tries, check)

    def command_int(self, command: int, params: Sequence[float] = (), *, frame: int,
                    x: int = 0, y: int = 0, z: float = 0.0, target_component: int = AUTOPILOT_COMPID,
                    timeout: float = COMMAND_TIMEOUT_S, tries: int = COMMAND_TRIES,
                    check: bool = True) -> CommandResult:
        """COMMAND_INT: params 1-4, then x/y (int, e.g. degE7) and z (float) in ``frame``."""
        p = [float(v) for v in params] + [0.0] * (4 - len(params))
        ts = self.target_system or 1
        msg = self.mav.command_int_encode(ts, target_component, frame, command, 0, 0, *p[:4],
                                          int(x), int(y), float(z))
        return self._transact(msg, (ts, target_component), timeout, tries, check)

    def _transact(self, msg, target, timeout, tries, check) -> CommandResult:
        tx = CommandTransaction(msg, target=target, own=self.own, timeout_s=timeout, tries=tries)
        t0 = self.clock()
        self.send(tx.start(t0))
        while not tx.done:
            for m in self.poll(POLL_S):
                if m.get_type() == "COMMAND_ACK":
                    tx.on_ack(m, (m.get_srcSystem(), m.get_srcComponent()), self.clock())
                    if tx.done:
                        break
            again = tx.tick(self.clock())
            if again is not None:
                self.send(again)
        reason = None
        if tx.result is not None and tx.result != mavlink2.MAV_RESULT_ACCEPTED:
            reason = self._reason(t0, target)
        res = CommandResult(tx.command, tx.result, tx.tries, self.clock() - t0, tx.progress,
                            tx.result_param2, reason, target)
        if check and not res.ok:
            raise command_error(res, self.url)
        return res

    # ------------------------------------------------------------ parameters
    def _bytewise(self, component: int) -> bool:
        hb = self.heartbeats.get((self.target_system or 1, component))
        return uses_bytewise(hb.autopilot if hb is not None else None)

    def _remember_param(self, m, src) -> ParamValue:
        name = param_name(m.param_id)
        pv = ParamValue(name, param_decode(m.param_value, m.param_type, self._bytewise(src[1])),
                        m.param_type, m.param_index, m.param_count, src[1])
        self._params.setdefault(src[1], {})[name] = pv
        return pv

    def cached_param(self, name: str, target_component: int = AUTOPILOT_COMPID) -> ParamValue | None:
        return self._params.get(target_component, {}).get(name)

    def _param_exchange(self, msg, name: str, component: int, timeout: float, tries: int) -> ParamValue | None:
        ts = self.target_system or 1

        def is_answer(m):
            return (m.get_type() == "PARAM_VALUE" and m.get_srcSystem() == ts
                    and m.get_srcComponent() == component and param_name(m.param_id) == name)
        for _ in range(max(1, tries)):
            self.send(msg)
            m = self.wait_for(is_answer, timeout, raise_on_timeout=False)
            if m is not None:
                return self._params[component][name]
        return None

    def param_get(self, name: str, *, target_component: int = AUTOPILOT_COMPID,
                  timeout: float = PARAM_TIMEOUT_S, tries: int = PARAM_TRIES) -> ParamValue:
        """PARAM_REQUEST_READ by name; raises ParamNotFound after every try."""
        ts = self.target_system or 1
        msg = self.mav.param_request_read_encode(ts, target_component, name.encode("ascii"), -1)
        pv = self._param_exchange(msg, name, target_component, timeout, tries)
        if pv is None:
            raise ParamNotFound(f"parameter {name}: no answer from component {ts}/{target_component} "
                                f"at {self.url} after {tries} tries (unknown name?)")
        return pv

    def param_set(self, name: str, value: float, *, target_component: int = AUTOPILOT_COMPID,
                  param_type: int | None = None, timeout: float = PARAM_TIMEOUT_S,
                  tries: int = PARAM_TRIES) -> ParamValue:
        """PARAM_SET and check the PARAM_VALUE echo (the value now in force).

        The type comes from ``param_type``, else from a cached PARAM_VALUE, else from a
        PARAM_REQUEST_READ first. Raises ParamNotFound, ParamRejected (echo differs: the
        vehicle refused; its STATUSTEXT reason is attached) or ValueError (value not
        representable in the type).
        """
        if param_type is None:
            known = self.cached_param(name, target_component) or self.param_get(
                name, target_component=target_component, timeout=timeout, tries=tries)
            param_type = known.type
        bytewise = self._bytewise(target_component)
        wire = param_encode(value, param_type, bytewise)
        want = param_decode(wire, param_type, bytewise)
        ts = self.target_system or 1
        msg = self.mav.param_set_encode(ts, target_component, name.encode("ascii"), wire, param_type)
        t0 = self.clock()
        pv = self._param_exchange(msg, name, target_component, timeout, tries)
        if pv is None:
            raise ParamNotFound(f"parameter {name}: PARAM_SET not answered by {ts}/{target_component} "
                                f"at {self.url} after {tries} tries")
        if not _same_value(pv.value, want):
            reason = self._reason(t0, (ts, target_component))
            raise ParamRejected(f"parameter {name}: vehicle kept {_fmt_num(pv.value)} instead of "
                                f"{_fmt_num(want)}" + (f": {reason}" if reason else ""), pv, reason)
        return pv

    def param_list(self, *, target_component: int = AUTOPILOT_COMPID, timeout: float = 5.0,
                   gap_s: float = PARAM_TIMEOUT_S, tries: int = PARAM_TRIES) -> list[ParamValue]:
        """Every parameter of a component (PARAM_REQUEST_LIST, then the missing indices one
        by one), ordered by index. Raises LinkTimeout when nothing comes or when some stay
        missing after ``tries`` rounds."""
        ts = self.target_system or 1
        got: dict[int, ParamValue] = {}
        count = None

        def collect(msgs):
            nonlocal count
            n = 0
            for m in msgs:
                if (m.get_type() == "PARAM_VALUE" and m.get_srcSystem() == ts
                        and m.get_srcComponent() == target_component):
                    pv = self._params[target_component][param_name(m.param_id)]
                    count = m.param_count
                    if 0 <= m.param_index < m.param_count and m.param_index not in got:
                        got[m.param_index] = pv
                        n += 1
            return n

        self.send(self.mav.param_request_list_encode(ts, target_component))
        end = self.clock() + timeout
        last_new = self.clock()
        while (count is None or len(got) < count) and self.clock() < end:
            if collect(self.poll(POLL_S)):
                last_new = self.clock()
            elif count is not None and self.clock() - last_new > gap_s:
                break
            elif count is None and self.clock() - last_new > gap_s * 2:
                self.send(self.mav.param_request_list_encode(ts, target_component))
                last_new = self.clock()
        if count is None:
            raise LinkTimeout(f"parameter list: no PARAM_VALUE from {ts}/{target_component} at "
                              f"{self.url} within {timeout:g} s")
        for _ in range(max(1, tries)):
            missing = [i for i in range(count) if i not in got]
            if not missing:
                break
            for i in missing:
                self.send(self.mav.param_request_read_encode(ts, target_component, b"", i))
            stop = self.clock() + gap_s
            while self.clock() < stop and any(i not in got for i in missing):
                collect(self.poll(POLL_S))
        missing = [i for i in range(count) if i not in got]
        if missing:
            raise LinkTimeout(f"parameter list: {len(missing)} of {count} never arrived "
                              f"(indices {missing[:8]}{'...' if len(missing) > 8 else ''})")
        return [got[i] for i in range(count)]

    # ------------------------------------------------------------ missions
    def _mission(self, start: Callable[[MissionClient, float], list], component: int) -> MissionOutcome:
        client = MissionClient(self.target_system or 1, component, own_system=self.own[0],
                               own_component=self.own[1])
        for out in start(client, self.clock()):
            self.send(out.msg)
        while client.busy:
            for m in self.poll(POLL_S):
                for out in client.handle(m, self.clock()):
                    self.send(out.msg)
            for out in client.tick(self.clock()):
                self.send(out.msg)
        outcome = client.outcome
        if not outcome.ok:
            raise MissionError(f"mission {outcome.operation.value} {outcome.result.value}: "
                               f"{outcome.detail} ({self.url})", outcome)
        return outcome

    def mission_upload(self, items: Iterable[MissionItem], *,
                       target_component: int = AUTOPILOT_COMPID) -> MissionOutcome:
        """Upload a mission (renumbered 0..n-1); raises MissionError, ValueError (bad item)."""
        items = list(items)
        return self._mission(lambda c, now: c.start_upload(items, now), target_component)

    def mission_download(self, *, target_component: int = AUTOPILOT_COMPID) -> list[MissionItem]:
        """The vehicle's mission; raises MissionError."""
        return list(self._mission(lambda c, now: c.start_download(now), target_component).items or ())

    def mission_clear(self, *, target_component: int = AUTOPILOT_COMPID) -> MissionOutcome:
        """Delete the vehicle's mission; raises MissionError."""
        return self._mission(lambda c, now: c.start_clear(now), target_component)


# ---------------------------------------------------------------------------- helpers
def command_name(command: int) -> str:
    e = mavlink2.enums["MAV_CMD"].get(command)
    return e.name.replace("MAV_CMD_", "") if e else str(command)


def command_error(res: CommandResult, url: str) -> CommandError:
    """The exception for a command result other than ACCEPTED."""
    what = f"{command_name(res.command)} ({res.command})"
    who = f"{res.target[0]}/{res.target[1]}"
    if res.result is None:
        return CommandTimeout(f"{what}: no COMMAND_ACK from {who} at {url} after {res.tries} tries "
                              f"({res.elapsed_s:.1f} s)", res)
    why = f": {res.reason}" if res.reason else ""
    if res.result == mavlink2.MAV_RESULT_DENIED:
        return CommandDenied(f"{what} denied by {who}{why}", res)
    if res.result == mavlink2.MAV_RESULT_UNSUPPORTED:
        return CommandUnsupported(f"{what} is not supported by {who}{why}", res)
    return CommandFailed(f"{what} {res.result_name.lower().replace('_', ' ')} by {who}{why}", res)


def _same_value(a, b) -> bool:
    if isinstance(a, int) or isinstance(b, int):
        return a == b
    fa = struct.unpack("<f", struct.pack("<f", a))[0] if math.isfinite(a) else a
    fb = struct.unpack("<f", struct.pack("<f", b))[0] if math.isfinite(b) else b
    return fa == fb or (math.isnan(fa) and math.isnan(fb))


def _fmt_num(v) -> str:
    return str(v) if isinstance(v, int) else f"{v:g}"


__all__ = [
    "DEFAULT_URL", "GCS_SYSID", "GCS_COMPID", "AUTOPILOT_COMPID", "Link", "LinkError", "LinkTimeout",
    "CommandError", "CommandDenied", "CommandUnsupported", "CommandFailed", "CommandTimeout",
    "ParamError", "ParamNotFound", "ParamRejected", "MissionError", "CommandResult", "ParamValue",
    "StatusText", "StatusTextAssembler", "CommandTransaction", "SeqTracker", "check_url", "param_encode", "param_decode",
    "px4_mode", "px4_mode_name", "heartbeat_mode", "is_armed", "uses_bytewise", "command_name",
    "command_error", "PX4_MODES",
]
