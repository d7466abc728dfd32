"""Vehicle side of the MAVLink parameter protocol for :class:`autopilot.params.ParamStore`:
a state machine without sockets or clock.

PARAM_REQUEST_LIST -> every PARAM_VALUE (count, index); PARAM_REQUEST_READ by name
(index -1) or index -> PARAM_VALUE; PARAM_SET -> the value in force as PARAM_VALUE (also
when refused, with a STATUSTEXT saying why), once saved (bursts are saved and applied
together: :class:`ParamServer`). Unknown names get no answer.

Encoding as PX4 (MAV_AUTOPILOT_PX4): REAL32 values travel as floats; INT32 values
bytewise, the int's four bytes in the float field (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE).
"""

from __future__ import annotations

from typing import Callable

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.params import INT_PARAM_TYPES, param_decode, param_encode
from ftsitl.mavlink.text import c_string as param_name
from ftsitl.mavlink.text import statustexts

from ..params import INT, ParamError

COMMIT_INTERVAL_S = 0.1
"""Shortest wall time between two saves of the parameter file (and gain refreshes)."""
COMMIT_SHARE = 0.02
"""Share of the wall time commits may take in the long run (re-computing the gains takes
15-100 ms on the node's loop): the commit time credit refills at this many s per s."""
COMMIT_BURST_S = 0.5
"""Commit time credit when rested (wall s): a ground station's few PARAM_SETs in a row are
committed at once; a flood is spaced to :data:`COMMIT_SHARE` once the credit is spent."""


def encode_value(spec, value: float) -> tuple[float, int]:
    """(float for PARAM_VALUE.param_value, MAV_PARAM_TYPE) of a parameter value."""
    if spec.type == INT:
        return param_encode(int(value), mavlink2.MAV_PARAM_TYPE_INT32), mavlink2.MAV_PARAM_TYPE_INT32
    return float(value), mavlink2.MAV_PARAM_TYPE_REAL32


def decode_value(spec, wire_value: float, wire_type: int) -> float:
    """The number a PARAM_SET means (bytewise for the integer types, as PX4 does)."""
    if spec.type == INT and wire_type in INT_PARAM_TYPES:
        return float(param_decode(wire_value, wire_type))
    return float(wire_value)


class SyncSaver:
    """Saves ``store`` at once (the default of :class:`ParamServer`): ``request()`` returns the
    save's number, ``saved`` the number of the last one done."""

    def __init__(self, store):
        self.store = store
        self.saved = 0

    def request(self) -> int:
        self.store.flush()
        self.saved += 1
        return self.saved


class ParamServer:
    """``store``: the ParamStore; ``on_commit(changed)`` is called with {name: value} when
    the values set since the last commit are applied (the node re-reads its gains there) and
    may return how long that took (wall s), which the commit time credit pays;
    ``saver``: what saves the file (:class:`SyncSaver` by default; the node's saves off its
    loop, and the answers wait until their save is done).

    Commits (one save of the parameter file and one ``on_commit``) come at most every
    ``commit_interval_s`` (wall s), and only while the commit time credit (wall s of
    ``on_commit``: :data:`COMMIT_BURST_S` when rested, refilled at :data:`COMMIT_SHARE` s per
    s) is not spent. A PARAM_SET in a quiet moment is saved, applied and answered at once; a
    burst is applied to the store as it comes but saved, re-read and answered together at
    the next commit (:meth:`tick`), so a flood of PARAM_SET costs at most one save and one
    gain refresh per interval and, in the long run, :data:`COMMIT_SHARE` of the wall time. A
    value is answered only once saved; a PARAM_SET that does not change the value commits
    nothing and is answered once the value's save is done.
    """

    def __init__(self, mav, store, on_commit: Callable[[dict], None] | None = None,
                 commit_interval_s: float = COMMIT_INTERVAL_S, saver=None):
        self.mav = mav
        self.store = store
        self.on_commit = on_commit
        self.saver = saver or SyncSaver(store)
        self.commit_interval_s = float(commit_interval_s)
        self._changed: dict[str, float] = {}
        self._waiting: list = []          # [(requester, index, save number or None, value)]
        self._saved_by: dict[int, int] = {}   # index -> the save that holds its last change
        self._next_commit = -float("inf")
        self._credit = COMMIT_BURST_S
        self._credit_at = None
        self.commits = 0

    def handle(self, msg, now: float | None = None, requester=None) -> list:
        """Messages to send back to the requester now for one PARAM_* message (``now``: wall
        s; None = commit at once). Answers held for a commit come from :meth:`tick`."""
        t = msg.get_type()
        if t == "PARAM_REQUEST_LIST":
            return [self._value(i) for i in range(len(self.store))]
        if t == "PARAM_REQUEST_READ":
            if msg.param_index >= 0:
                return [self._value(msg.param_index)] if msg.param_index < len(self.store) else []
            i = self.store.index.get(param_name(msg.param_id))
            return [] if i is None else [self._value(i)]
        if t == "PARAM_SET":
            return self._set(msg, now, requester)
        return []

    def _set(self, msg, now, requester) -> list:
        name = param_name(msg.param_id)
        i = self.store.index.get(name)
        if i is None:
            return []
        spec = self.store.specs[i]
        try:
            value = decode_value(spec, msg.param_value, msg.param_type)
            if spec.check(value) == self.store.get(name) and name not in self._changed:
                return self._answer(requester, i, self._saved_by.get(i, 0))   # no change: nothing to do
            self._changed[name] = self.store.set(name, value, save=False)
        except ParamError as e:
            return [self._value(i)] + statustexts(self.mav, mavlink2.MAV_SEVERITY_WARNING, str(e))
        if now is not None and now < self._next_commit:
            self._waiting.append((requester, i, None, None))
            return []
        return self._answer(requester, i, self._commit(now))

    def _answer(self, requester, i: int, ticket: int) -> list:
        """The value in force of parameter ``i`` now if the save ``ticket`` is done, else held
        (with that value) until it is."""
        if self.saver.saved >= ticket:
            return [self._value(i)]
        self._waiting.append((requester, i, ticket, self.store.get(self.store.specs[i].name)))
        return []

    def tick(self, now: float) -> list[tuple[object, object]]:
        """Commit what is due; returns (requester, PARAM_VALUE) for the answers whose save is done."""
        if self._changed and now >= self._next_commit:
            ticket = self._commit(now)
            get = self.store.get
            self._waiting = [(r, i, ticket, get(self.store.specs[i].name)) if t is None else (r, i, t, v)
                             for r, i, t, v in self._waiting]
        saved = self.saver.saved
        done = [(r, i, v) for r, i, t, v in self._waiting if t is not None and t <= saved]
        if done:
            self._waiting = [w for w in self._waiting if w[2] is None or w[2] > saved]
        return [(requester, self._value(i, v)) for requester, i, v in done]

    def _commit(self, now) -> int:
        """Apply and save what changed; returns the save's number (the values it holds are
        the store's now, answered as such once it is done)."""
        changed, self._changed = self._changed, {}
        took = self.on_commit(changed) if self.on_commit and changed else None
        if now is None:
            self._next_commit = -float("inf")
        else:
            if self._credit_at is not None:
                self._credit = min(COMMIT_BURST_S, self._credit + (now - self._credit_at) * COMMIT_SHARE)
            self._credit -= took or 0.0
            self._credit_at = now
            owed = max(0.0, -self._credit) / COMMIT_SHARE      # until the credit is back above 0
            self._next_commit = now + max(self.commit_interval_s, owed)
        self.commits += 1
        ticket = self.saver.request()
        self._saved_by.update((self.store.index[name], ticket) for name in changed)
        return ticket

    def _value(self, i: int, value: float | None = None):
        """PARAM_VALUE of parameter ``i``: ``value`` (what a save held), else the one in force."""
        spec = self.store.specs[i]
        v, typ = encode_value(spec, self.store.get(spec.name) if value is None else value)
        return self.mav.param_value_encode(spec.name.encode(), v, typ, len(self.store), i)
