"""Which telemetry messages are due, on the simulation clock: a pure scheduler.

Times are simulation microseconds (the ``time_usec`` of the sensor samples, 2000 us per
control tick); the scheduler is asked after each answered sample and names only the
messages that are due, so in lockstep at 15x real time a ground station gets the same
samples per simulated second as at 1x. Messages on another clock (HEARTBEAT: 1 Hz wall) are
``fixed``: their interval is reported and cannot be set.

Interval semantics are MAVLink's MAV_CMD_SET_MESSAGE_INTERVAL (511) and
MAV_CMD_GET_MESSAGE_INTERVAL (510), for every ground-station link at once:

* set: 0 = the default rate, -1 = off, > 0 = that interval in simulation us (at least one
  control tick, 2000 us); other values and ``fixed`` messages: DENIED; messages not
  streamed: UNSUPPORTED. A changed stream is due at once.
* get: the interval in us, -1 when off, 0 for a message not streamed.

Phases: the streams start a few ticks apart ((k + 1) x 3 ticks for the k-th), so no one
sample pays for every stream; the ``paired`` messages share phase 0 (LOCAL_POSITION_NED and
GLOBAL_POSITION_INT: same time_boot_ms, a client can pair them). A stream far behind (a
restart, a rate change) is not sent in a burst: its next time is one interval ahead.
"""

from __future__ import annotations

from ftsitl.mavlink import mavlink2

TICK_US = 2000
"""Simulation us per control tick (500 Hz): the shortest interval."""
PHASE_TICKS = 3
"""Ticks between the start phases of consecutive streams."""


def default_interval_us(rate_hz: float) -> int:
    """Interval (simulation us) of a rate in Hz; 0 (off) for a rate <= 0."""
    return int(round(1e6 / rate_hz)) if rate_hz > 0 else 0


class StreamScheduler:
    """``rates_hz``: message id -> default rate (Hz of simulation time; 0 = off), in the
    order the messages are sent when due together; ``paired``: ids that start at phase 0;
    ``fixed``: id -> interval (us) of messages paced elsewhere. ``next_due``: simulation us
    of the earliest due stream (inf: none on), cheap to compare after every sample."""

    def __init__(self, rates_hz: dict, paired=(), fixed: dict | None = None):
        self.rates_hz = dict(rates_hz)
        self.fixed = dict(fixed or {})
        self._streams: dict = {}    # id -> [interval us (0 = off), next due us]
        for k, (mid, hz) in enumerate(self.rates_hz.items()):
            interval = default_interval_us(hz)
            phase = 0 if mid in paired else (k + 1) * PHASE_TICKS * TICK_US
            self._streams[mid] = [interval, phase % interval if interval else 0]
        self._update_due()

    def __contains__(self, mid) -> bool:
        return mid in self._streams

    def _update_due(self) -> None:
        dues = [s[1] for s in self._streams.values() if s[0] > 0]
        self.next_due = min(dues) if dues else float("inf")

    def due(self, t_usec: int) -> list:
        """The ids due at ``t_usec`` (in ``rates_hz`` order), each moved to its next time."""
        out = []
        for mid, s in self._streams.items():
            interval = s[0]
            if interval and t_usec >= s[1]:
                s[1] += interval
                if s[1] <= t_usec:        # far behind (restart, rate change): no burst
                    s[1] = t_usec + interval
                out.append(mid)
        self._update_due()
        return out

    def restart(self, t_usec: int) -> None:
        """The simulation clock restarted at ``t_usec``: every stream is due there."""
        for s in self._streams.values():
            s[1] = t_usec
        self._update_due()

    def set_interval(self, mid: int, interval_us: float, now_usec: int) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL for message ``mid`` at simulation time ``now_usec``;
        returns the MAV_RESULT."""
        if mid in self.fixed:
            return mavlink2.MAV_RESULT_DENIED
        if mid not in self._streams:
            return mavlink2.MAV_RESULT_UNSUPPORTED
        if interval_us == 0:
            interval = default_interval_us(self.rates_hz[mid])
        elif interval_us == -1:
            interval = 0
        elif interval_us > 0:
            interval = max(TICK_US, int(round(interval_us)))   # at most one per control tick
        else:
            return mavlink2.MAV_RESULT_DENIED
        s = self._streams[mid]
        s[0] = interval
        s[1] = now_usec if now_usec > 0 else 0
        self._update_due()
        return mavlink2.MAV_RESULT_ACCEPTED

    def interval_us(self, mid: int) -> int:
        """MAV_CMD_GET_MESSAGE_INTERVAL: us, -1 = off, 0 = not streamed."""
        if mid in self.fixed:
            return self.fixed[mid]
        s = self._streams.get(mid)
        if s is None:
            return 0
        return s[0] if s[0] else -1
