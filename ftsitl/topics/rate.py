"""Which topics are due, on the simulation clock (pure).

Each topic has a rate in Hz of simulation time (its parameter); 0 is off and any rate at
or above the control rate publishes every control tick. A topic is due when the sample's
time reaches its next time; the next time is one interval on (a topic far behind, after
a restart or a rate change, is not sent in a burst), and :attr:`RateDivider.next_due` is
the earliest of them, cheap to compare after every step. The k-th topic starts k x
``phase_us`` late (0: all together), to spread topics over the steps when that matters more
than the total cost (see :class:`ftsitl.topics.bus.TopicSet`).
"""

from __future__ import annotations

import math

INF = math.inf


def interval_us(rate_hz: float) -> int:
    """Interval (simulation us) of a rate; 0 (off) for a rate <= 0 or not finite."""
    if not (rate_hz > 0) or not math.isfinite(rate_hz):
        return 0
    return max(1, int(round(1e6 / rate_hz)))


class RateDivider:
    """``rates_hz``: topic -> rate (Hz of simulation time, 0 off); ``phase_us``: the start
    offset between consecutive topics (a control tick; 0: all start together)."""

    def __init__(self, rates_hz: dict, phase_us: int = 0):
        self._slots: dict = {}   # topic -> [interval us (0 off), next due us, phase us]
        for k, (name, hz) in enumerate(rates_hz.items()):
            iv = interval_us(hz)
            phase = k * int(phase_us) % iv if iv else 0
            self._slots[name] = [iv, phase, phase]
        self._update()

    def _update(self) -> None:
        dues = [s[1] for s in self._slots.values() if s[0]]
        self.next_due = min(dues) if dues else INF

    def rate_hz(self, name) -> float:
        iv = self._slots[name][0]
        return 1e6 / iv if iv else 0.0

    def set_rate(self, name, rate_hz: float, now_us: int = 0) -> None:
        """A new rate for ``name`` (KeyError for an unknown topic), due from ``now_us`` on its
        grid: at the first time at or after ``now_us`` that is its phase plus a whole number of
        its intervals, so topics of equal rates set at different steps (one PARAM_SET each) still
        go out together, as they start (see :class:`ftsitl.topics.bus.TopicSet`)."""
        s = self._slots[name]
        s[0] = interval_us(rate_hz)
        s[2] = s[2] % s[0] if s[0] else 0
        now = max(0, int(now_us))
        s[1] = now + (s[2] - now) % s[0] if s[0] else now
        self._update()

    def due(self, t_us: int) -> list:
        """The topics due at ``t_us`` (in declaration order), each moved to its next time."""
        out = []
        earliest = INF
        for name, s in self._slots.items():
            iv = s[0]
            if iv:
                if t_us >= s[1]:
                    s[1] += iv
                    if s[1] <= t_us:
                        s[1] = t_us + iv
                    out.append(name)
                if s[1] < earliest:
                    earliest = s[1]
        self.next_due = earliest
        return out

    def restart(self, t_us: int) -> None:
        """The simulation clock went back to ``t_us``: every topic is due from there (each
        after its phase)."""
        for s in self._slots.values():
            s[1] = int(t_us) + s[2]
        self._update()
