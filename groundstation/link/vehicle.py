"""A ground-station link to one vehicle: commands, parameters and missions over a Connection.

``Link(url)`` is a :class:`.connection.Connection` (the socket, the bookkeeping, the bounded
waits) that also drives the vehicle's protocols. Every method that talks to the vehicle takes
``to`` (an address to send to instead of the vehicle's; e.g. a plant's own port) and reports
failure as a ``LinkError`` with a one-line ``str()``:

* ``command_long()`` / ``command_int()``: COMMAND_LONG / COMMAND_INT answered by a matching
  COMMAND_ACK (same command, from the addressed component, to us or to 0), by the rules of
  :class:`.transactions.CommandTransaction` (MAVSDK's: 0.5 s per try, 4 tries).
  ``CommandDenied`` (with the vehicle's STATUSTEXT reason when one came),
  ``CommandUnsupported``, ``CommandFailed`` (FAILED, TEMPORARILY_REJECTED, CANCELLED) and
  ``CommandTimeout`` (a ``LinkTimeout``; the message gives the tries and the per-try wait).
* ``param_get`` / ``param_set`` / ``param_list``: PARAM_REQUEST_READ / PARAM_SET /
  PARAM_REQUEST_LIST with PX4's bytewise encoding of integers (the int's four bytes in the
  float field) for PX4 and generic autopilots. ``param_set`` checks the PARAM_VALUE echo:
  a different value in force is ``ParamRejected`` (with the vehicle's reason);
  ``ParamNotFound`` when the component never answers for that name.
* ``mission_upload`` / ``mission_download`` / ``mission_clear``: drive
  :class:`groundstation.mission.client.MissionClient`; ``MissionError`` on failure.
* ``setup_signing(key)``: SETUP_SIGNING to the autopilot (signed with the key we sign with
  now, if any), the vehicle's "Signing: ..." STATUSTEXT awaited, then we sign with the new
  key (None: an all-zero key, signing off). ``SigningRefused`` when the vehicle says no
  (armed), ``LinkTimeout`` when it stays silent (it has another key: sign with that one).
"""
from __future__ import annotations

import math
import re
import struct
from typing import Callable, Iterable, Sequence

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.mission import MissionItem
from ftsitl.mavlink.params import param_decode, param_encode, uses_bytewise
from ftsitl.mavlink.ports import AUTOPILOT_COMPID
from ftsitl.mavlink.signing import KEY_LEN, signing_timestamp
from ftsitl.mavlink.text import c_string as param_name

from ..mission.client import MissionClient, MissionOutcome
from .connection import POLL_S, Address, Connection
from .errors import LinkTimeout, MissionError, ParamNotFound, ParamRejected, SigningRefused, command_error
from .transactions import COMMAND_TIMEOUT_S, COMMAND_TRIES, CommandTransaction
from .values import CommandResult, ParamValue

PARAM_TIMEOUT_S = 0.5
PARAM_TRIES = 4
REASON_WAIT_S = 0.3   # after a refusal, how long to wait for the STATUSTEXT saying why
_DENIED_PREFIX = re.compile(r"^Command \d+ denied:\s*")


class Link(Connection):
    """A GCS connection to one vehicle (see the module docstring and :class:`Connection`)."""

    def __init__(self, *args, **kw):
        self._params: dict[int, dict[str, ParamValue]] = {}   # last PARAM_VALUE per component, name
        super().__init__(*args, **kw)

    def _received(self, m, src, now) -> None:
        super()._received(m, src, now)
        if m.get_type() == "PARAM_VALUE":
            self._remember_param(m, src)

    def setup_signing(self, key: bytes | None, *, timeout: float = 1.0, tries: int = 3) -> str:
        """Give the vehicle the signing ``key`` (None: turn signing off); returns its answer
        (see the module docstring)."""
        ts = self.target_system or 1
        raw = bytes(key) if key is not None else bytes(KEY_LEN)
        msg = self.mav.setup_signing_encode(ts, AUTOPILOT_COMPID, list(raw),
                                            signing_timestamp() if key is not None else 0)
        for _ in range(max(1, tries)):
            t0 = self.clock()
            self.send(msg)
            st = self.wait_statustext(lambda s: s.sysid == ts and s.text.startswith("Signing:"), timeout,
                                      since=t0)
            if st is None:
                continue
            if "refused" in st.text:
                raise SigningRefused(f"SETUP_SIGNING: the vehicle says {st.text!r}")
            self.set_signing_key(key)
            return st.text
        raise LinkTimeout(f"SETUP_SIGNING: no answer from {ts}/1 at {self.url} after {tries} tries "
                          "(is it signing with another key?)")

    def _reason(self, t0: float, src: tuple[int, int], command: int | None = None) -> str | None:
        """The vehicle's reason for a refusal: of ``command``, its STATUSTEXT "Command <command>
        denied: ..." since ``t0`` (this autopilot's form), waiting up to REASON_WAIT_S for it;
        without one (or no command), its last warning-or-worse STATUSTEXT since ``t0`` (an
        unrelated warning, e.g. "Sensor data back", may come between the ACK and the refusal's
        text). From ``src``; compid 0: any component."""
        def from_src(st):
            return (st.sysid == src[0] and (src[1] == 0 or st.compid == src[1])
                    and st.severity <= mavlink2.MAV_SEVERITY_WARNING)
        st = None
        if command is not None:
            prefix = f"Command {command} denied:"
            st = self.wait_statustext(lambda s: from_src(s) and s.text.startswith(prefix), REASON_WAIT_S,
                                      since=t0)
        if st is None:
            st = self.wait_statustext(from_src, REASON_WAIT_S if command is None else 0.0, since=t0)
        if st is None:
            return None
        return _DENIED_PREFIX.sub("", st.text) or st.text

    # ------------------------------------------------------------ commands
    def command_long(self, command: int, params: Sequence[float] = (), *,
                     target_component: int = AUTOPILOT_COMPID, timeout: float = COMMAND_TIMEOUT_S,
                     tries: int = COMMAND_TRIES, check: bool = True,
                     to: Address | None = None) -> CommandResult:
        """Send COMMAND_LONG (params padded with 0 to 7) and wait for its COMMAND_ACK.

        With ``check`` (default) anything but ACCEPTED raises the matching CommandError.
        """
        p = [float(v) for v in params]
        if len(p) > 7:
            raise ValueError("COMMAND_LONG has 7 params")
        p += [0.0] * (7 - len(p))
        ts = self.target_system or 1
        msg = self.mav.command_long_encode(ts, target_component, command, 0, *p)
        return self._transact(msg, (ts, target_component), timeout, tries, check, to)

    def command_int(self, command: int, params: Sequence[float] = (), *, frame: int,
                    x: int = 0, y: int = 0, z: float = 0.0, target_component: int = AUTOPILOT_COMPID,
                    timeout: float = COMMAND_TIMEOUT_S, tries: int = COMMAND_TRIES,
                    check: bool = True, to: Address | None = None) -> CommandResult:
        """COMMAND_INT: params 1-4, then x/y (int, e.g. degE7) and z (float) in ``frame``."""
        p = [float(v) for v in params] + [0.0] * (4 - len(params))
        ts = self.target_system or 1
        msg = self.mav.command_int_encode(ts, target_component, frame, command, 0, 0, *p[:4],
                                          int(x), int(y), float(z))
        return self._transact(msg, (ts, target_component), timeout, tries, check, to)

    def _transact(self, msg, target, timeout, tries, check, to) -> CommandResult:
        tx = CommandTransaction(msg, target=target, own=self.own, timeout_s=timeout, tries=tries)
        t0 = self.clock()
        self.send(tx.start(t0), to)
        while not tx.done:
            for m in self.poll(POLL_S):
                if m.get_type() == "COMMAND_ACK":
                    tx.on_ack(m, (m.get_srcSystem(), m.get_srcComponent()), self.clock())
                    if tx.done:
                        break
            again = tx.tick(self.clock())
            if again is not None:
                self.send(again, to)
        reason = None
        if tx.result is not None and tx.result != mavlink2.MAV_RESULT_ACCEPTED:
            reason = self._reason(t0, target, tx.command)
        res = CommandResult(tx.command, tx.result, tx.tries, self.clock() - t0, tx.progress,
                            tx.result_param2, reason, target, timeout)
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
        """The last PARAM_VALUE heard for ``name`` from the component (None if none)."""
        return self._params.get(target_component, {}).get(name)

    def _param_exchange(self, msg, name: str, component: int, timeout: float, tries: int,
                        to: Address | None) -> ParamValue | None:
        ts = self.target_system or 1

        def is_answer(m):
            return (m.get_type() == "PARAM_VALUE" and m.get_srcSystem() == ts
                    and m.get_srcComponent() == component and param_name(m.param_id) == name)
        # read what is already queued first: PARAM_VALUE has no request id, so an older
        # answer of the same name (a read, a list, another client's set) left in the socket
        # would be taken for this exchange's echo
        for _ in range(16):
            if not self.poll(0.0):
                break
        for _ in range(max(1, tries)):
            self.send(msg, to)
            m = self.wait_for(is_answer, timeout, raise_on_timeout=False)
            if m is not None:
                return self._params[component][name]
        return None

    def param_get(self, name: str, *, target_component: int = AUTOPILOT_COMPID,
                  timeout: float = PARAM_TIMEOUT_S, tries: int = PARAM_TRIES,
                  to: Address | None = None) -> ParamValue:
        """PARAM_REQUEST_READ by name; raises ParamNotFound after every try."""
        ts = self.target_system or 1
        msg = self.mav.param_request_read_encode(ts, target_component, name.encode("ascii"), -1)
        pv = self._param_exchange(msg, name, target_component, timeout, tries, to)
        if pv is None:
            raise ParamNotFound(f"parameter {name}: no answer from component {ts}/{target_component} "
                                f"at {self.url} after {tries} tries (unknown name?)")
        return pv

    def param_set(self, name: str, value: float, *, target_component: int = AUTOPILOT_COMPID,
                  param_type: int | None = None, timeout: float = PARAM_TIMEOUT_S,
                  tries: int = PARAM_TRIES, to: Address | None = None) -> ParamValue:
        """PARAM_SET and check the PARAM_VALUE echo (the value now in force).

        The type comes from ``param_type``, else from a cached PARAM_VALUE, else from a
        PARAM_REQUEST_READ first. Raises ParamNotFound, ParamRejected (echo differs: the
        vehicle refused; its STATUSTEXT reason is attached) or ValueError (value not
        representable in the type).
        """
        if param_type is None:
            known = self.cached_param(name, target_component) or self.param_get(
                name, target_component=target_component, timeout=timeout, tries=tries, to=to)
            param_type = known.type
        bytewise = self._bytewise(target_component)
        wire = param_encode(value, param_type, bytewise)
        want = param_decode(wire, param_type, bytewise)
        ts = self.target_system or 1
        msg = self.mav.param_set_encode(ts, target_component, name.encode("ascii"), wire, param_type)
        t0 = self.clock()
        pv = self._param_exchange(msg, name, target_component, timeout, tries, to)
        if pv is None:
            raise ParamNotFound(f"parameter {name}: PARAM_SET not answered by {ts}/{target_component} "
                                f"at {self.url} after {tries} tries")
        if not _same_value(pv.value, want):
            reason = self._reason(t0, (ts, target_component))
            raise ParamRejected(f"parameter {name}: vehicle kept {_fmt_num(pv.value)} instead of "
                                f"{_fmt_num(want)}" + (f": {reason}" if reason else ""), pv, reason)
        return pv

    def param_list(self, *, target_component: int = AUTOPILOT_COMPID, timeout: float = 5.0,
                   gap_s: float = PARAM_TIMEOUT_S, tries: int = PARAM_TRIES,
                   to: Address | None = None) -> list[ParamValue]:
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

        self.send(self.mav.param_request_list_encode(ts, target_component), to)
        end = self.clock() + timeout
        last_new = self.clock()
        while (count is None or len(got) < count) and self.clock() < end:
            if collect(self.poll(POLL_S)):
                last_new = self.clock()
            elif count is not None and self.clock() - last_new > gap_s:
                break
            elif count is None and self.clock() - last_new > gap_s * 2:
                self.send(self.mav.param_request_list_encode(ts, target_component), to)
                last_new = self.clock()
        if count is None:
            raise LinkTimeout(f"parameter list: no PARAM_VALUE from {ts}/{target_component} at "
                              f"{self.url} within {timeout:g} s")
        for _ in range(max(1, tries)):
            missing = [i for i in range(count) if i not in got]
            if not missing:
                break
            for i in missing:
                self.send(self.mav.param_request_read_encode(ts, target_component, b"", i), to)
            stop = self.clock() + gap_s
            while self.clock() < stop and any(i not in got for i in missing):
                collect(self.poll(POLL_S))
        missing = [i for i in range(count) if i not in got]
        if missing:
            raise LinkTimeout(f"parameter list: {len(missing)} of {count} never arrived "
                              f"(indices {missing[:8]}{'...' if len(missing) > 8 else ''})")
        return [got[i] for i in range(count)]

    # ------------------------------------------------------------ missions
    def _mission(self, start: Callable[[MissionClient, float], list], component: int,
                 to: Address | None) -> MissionOutcome:
        client = MissionClient(self.target_system or 1, component, own_system=self.own[0],
                               own_component=self.own[1])
        for out in start(client, self.clock()):
            self.send(out.msg, to)
        while client.busy:
            for m in self.poll(POLL_S):
                for out in client.handle(m, self.clock()):
                    self.send(out.msg, to)
            for out in client.tick(self.clock()):
                self.send(out.msg, to)
        outcome = client.outcome
        if not outcome.ok:
            raise MissionError(f"mission {outcome.operation.value} {outcome.result.value}: "
                               f"{outcome.detail} ({self.url})", outcome)
        return outcome

    def mission_upload(self, items: Iterable[MissionItem], *, target_component: int = AUTOPILOT_COMPID,
                       to: Address | None = None) -> MissionOutcome:
        """Upload a mission (renumbered 0..n-1); raises MissionError, ValueError (bad item)."""
        items = list(items)
        return self._mission(lambda c, now: c.start_upload(items, now), target_component, to)

    def mission_download(self, *, target_component: int = AUTOPILOT_COMPID,
                         to: Address | None = None) -> list[MissionItem]:
        """The vehicle's mission; raises MissionError."""
        return list(self._mission(lambda c, now: c.start_download(now), target_component, to).items or ())

    def mission_clear(self, *, target_component: int = AUTOPILOT_COMPID,
                      to: Address | None = None) -> MissionOutcome:
        """Delete the vehicle's mission; raises MissionError."""
        return self._mission(lambda c, now: c.start_clear(now), target_component, to)


def _same_value(a, b) -> bool:
    """Equal as the vehicle stores them: ints exactly, floats as float32 (NaN equals NaN)."""
    if isinstance(a, int) or isinstance(b, int):
        return a == b
    fa = struct.unpack("<f", struct.pack("<f", a))[0] if math.isfinite(a) else a
    fb = struct.unpack("<f", struct.pack("<f", b))[0] if math.isfinite(b) else b
    return fa == fb or (math.isnan(fa) and math.isnan(fb))


def _fmt_num(v) -> str:
    return str(v) if isinstance(v, int) else f"{v:g}"
