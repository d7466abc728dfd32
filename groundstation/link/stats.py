"""Link statistics: per-source message counts, sequence-number gaps and a recent message rate."""
from __future__ import annotations

from collections import deque

RATE_WINDOW_S = 2.0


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
