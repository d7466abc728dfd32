"""What changes the world while the plant node runs, decided without sockets: the timed
events of an events file (:mod:`sitl_plant.events`) at their ticks, and failure injection
by MAV_CMD_INJECT_FAILURE.

Timed events: an event at time t is applied at control tick :func:`~sitl_plant.events.event_tick`
(t), before that tick's sensor sample, in time order (then file order); a refused one is
reported, not raised (:meth:`EventSchedule.apply_due`).

MAV_CMD_INJECT_FAILURE (420, COMMAND_LONG or COMMAND_INT addressed to the plant or to
component 0), :func:`injection`: param1 = FAILURE_UNIT_SYSTEM_MOTOR (101); param2 =
FAILURE_TYPE_OK (0, effectiveness 1), FAILURE_TYPE_OFF (1, effectiveness 0: the propeller is
lost) or FAILURE_TYPE_WRONG (4: partial, effectiveness = param4 in [0, 1]); param3 = rotor
1..4, 0 = all. Result ACCEPTED; DENIED for a bad rotor or effectiveness; UNSUPPORTED for
other units, types and commands (no answer at all to another command sent to component 0).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ftsitl.mavlink import mavlink2

from ..events import CONTROL_RATE_HZ, apply_event, event_tick

FAILURE_TYPE_WRONG = 4


class EventSchedule:
    """The timed events of one run (any order in; applied sorted by time). ``next_tick``:
    the tick of the next event not yet applied (inf: none left), cheap to check per tick."""

    def __init__(self, events=()):
        self.events = sorted(events, key=lambda e: e.t)
        self._ticks = [event_tick(e.t) for e in self.events]
        self._next = 0
        self.next_tick = self._ticks[0] if self._ticks else math.inf

    def due(self, tick: int) -> list:
        """The events not yet applied whose tick is ``tick`` or earlier, now taken."""
        out = []
        while self._next < len(self.events) and self._ticks[self._next] <= tick:
            out.append(self.events[self._next])
            self._next += 1
        self.next_tick = self._ticks[self._next] if self._next < len(self._ticks) else math.inf
        return out

    def skip_to(self, tick: int) -> None:
        """Drop the events before ``tick`` unapplied (a world resumed from a checkpoint already
        has them)."""
        while self._next < len(self.events) and self._ticks[self._next] < tick:
            self._next += 1
        self.next_tick = self._ticks[self._next] if self._next < len(self._ticks) else math.inf

    def apply_due(self, world, tick: int) -> list[str]:
        """Apply the events due at ``tick`` to ``world``; one log line each."""
        lines = []
        for ev in self.due(tick):
            try:
                what = apply_event(world, ev)
            except ValueError as e:
                what = f"refused: {e}"
            lines.append(f"event at t = {tick / CONTROL_RATE_HZ:.3f} s: {ev.kind}: {what}")
        return lines


class Injection(NamedTuple):
    """The answer to a command: ``result`` (MAV_RESULT, None = no answer), and when ACCEPTED
    the ``rotors`` (1..4) to set to ``effectiveness``."""

    result: int | None
    rotors: tuple = ()
    effectiveness: float = 1.0


def injection(command: int, unit: float, ftype: float, inst: float, p4: float, broadcast: bool) -> Injection:
    """Decide a COMMAND_LONG / COMMAND_INT to the plant (``broadcast``: target component 0)."""
    if command != mavlink2.MAV_CMD_INJECT_FAILURE:
        return Injection(None if broadcast else mavlink2.MAV_RESULT_UNSUPPORTED)
    if unit != mavlink2.FAILURE_UNIT_SYSTEM_MOTOR or ftype not in (
            mavlink2.FAILURE_TYPE_OK, mavlink2.FAILURE_TYPE_OFF, FAILURE_TYPE_WRONG):
        return Injection(mavlink2.MAV_RESULT_UNSUPPORTED)
    if inst not in (0, 1, 2, 3, 4):
        return Injection(mavlink2.MAV_RESULT_DENIED)
    if ftype == mavlink2.FAILURE_TYPE_OK:
        eff = 1.0
    elif ftype == mavlink2.FAILURE_TYPE_OFF:
        eff = 0.0
    else:
        eff = p4
        if not (0.0 <= eff <= 1.0):
            return Injection(mavlink2.MAV_RESULT_DENIED)
    rotors = (1, 2, 3, 4) if inst == 0 else (int(inst),)
    return Injection(mavlink2.MAV_RESULT_ACCEPTED, rotors, eff)
