"""The kill matrix: kill -9 and SIGSTOP of each process at random moments of a mission
(issue 14). One cell = one (process, signal): one :class:`~.flight.MissionFlight`, disturbed
``moments`` times while the vehicle flies the mission, then flown to its end.

Each disturbance: the signal; for SIGSTOP a SIGCONT ``stop_s`` later (longer than the
detection bounds); for kill -9 ``groundstation sitl``'s supervisor restarts the process from
its saved state. Detection, by who is left:

* autopilot SIGKILL: the supervisor sees it dead (and the plant logs "autopilot silent");
* autopilot SIGSTOP: the plant logs "autopilot silent" (``--ap-timeout`` 0.25 s wall);
* plant SIGKILL / SIGSTOP: the autopilot's STATUSTEXT "Sensor data lost" (100 ms of sim
  time without a sample) reaches the ground station.

``detect_s`` is wall time from the signal to that, as this process observes it (polls of
10 ms). Recovered: the autopilot's LOCAL_POSITION_NED (streamed on simulation time) flows
again. A disturbance not recovered within ``recover_s`` is a hang and ends the cell.
"""
from __future__ import annotations

import os
import random
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

from .flight import MissionFlight

CASES = (("autopilot", signal.SIGKILL), ("autopilot", signal.SIGSTOP),
         ("plant", signal.SIGKILL), ("plant", signal.SIGSTOP))
STOP_S = 0.8
RECOVER_S = 40.0


@dataclass
class Disturbance:
    at_s: float                    # wall s after the mission started
    item: int                      # the last item reached then
    detect_s: float | None = None
    recover_s: float | None = None


@dataclass
class Cell:
    process: str
    signal: str
    disturbances: list = field(default_factory=list)
    completed: bool = False
    hang: str | None = None
    wall_s: float = 0.0
    restarts: int = 0

    @property
    def detect_max_s(self) -> float | None:
        ds = [d.detect_s for d in self.disturbances]
        return None if not ds or None in ds else max(ds)


class _Driver:
    def __init__(self, flight: MissionFlight, process: str, sig: int, moments: int, rng, gap, stop_s):
        self.f, self.process, self.sig = flight, process, sig
        self.moments, self.rng, self.gap, self.stop_s = moments, rng, gap, stop_s
        self.cell = Cell(process, signal.Signals(sig).name)
        self.next_at = time.monotonic() + rng.uniform(*gap)
        self.current: Disturbance | None = None
        self.t_signal = 0.0
        self.cont_at = None
        self.positions = 0
        self.seen_positions = 0
        flight.obs.add_listener(self._count)

    def _count(self, m):
        if m.get_type() == "LOCAL_POSITION_NED":
            self.positions += 1

    def _proc(self):
        return getattr(self.f.sitl, self.process)

    def _flying(self) -> bool:
        r = self.f.reached
        return bool(r) and r[-1] < self.f.last_item - 1

    def _detected(self) -> bool:
        if self.process == "plant":
            return any(s.time >= self.t_mono and s.text.startswith("Sensor data lost")
                       for s in self.f.obs.statustexts)
        if self.sig == signal.SIGKILL:
            return any(t >= self.t_signal for t, _ in self.f.restarts)
        text = (self.f.tmp / "plant.log").read_text(errors="replace")
        return text.count("autopilot silent") > self.silent_before

    def __call__(self, f: MissionFlight) -> None:
        now = time.monotonic()
        d = self.current
        if d is None:
            if len(self.cell.disturbances) < self.moments and now >= self.next_at and self._flying():
                self._disturb(now)
            return
        if d.detect_s is None and self._detected():
            d.detect_s = round(now - self.t_signal, 3)
        if self.cont_at is not None and now >= self.cont_at:
            os.kill(self._proc().pid, signal.SIGCONT)
            self.cont_at = None
        if self.cont_at is None and d.detect_s is not None and self.positions >= self.seen_positions + 10:
            d.recover_s = round(now - self.t_signal, 3)
            self.current = None
            self.next_at = now + self.rng.uniform(*self.gap)
        elif now - self.t_signal > RECOVER_S:
            self.cell.hang = (f"{self.process} {self.cell.signal} at {d.at_s:.1f} s: "
                              f"not recovered in {RECOVER_S:g} s")
            raise _Hang(self.cell.hang)

    def _disturb(self, now):
        self.silent_before = (self.f.tmp / "plant.log").read_text(errors="replace").count("autopilot silent")
        self.t_mono = self.f.obs.clock()
        self.seen_positions = self.positions
        self.current = Disturbance(round(now - self.f.t0, 3), self.f.reached[-1])
        self.cell.disturbances.append(self.current)
        self.t_signal = time.monotonic()
        os.kill(self._proc().pid, self.sig)
        if self.sig == signal.SIGSTOP:
            self.cont_at = self.t_signal + self.stop_s


class _Hang(RuntimeError):
    pass


def run_cell(process: str, sig: int, *, moments: int = 20, seed: int = 1, tmp: str | Path | None = None,
             speed: float = 2.0, loops: int = 6, gap=(0.5, 1.5), stop_s: float = STOP_S,
             timeout: float = 900.0) -> Cell:
    """One cell of the matrix (see the module docstring)."""
    flight = MissionFlight(tmp, speed=speed, loops=loops).start()
    driver = None
    try:
        flight.launch()
        driver = _Driver(flight, process, sig, moments, random.Random(seed), gap, stop_s)
        try:
            driver.cell.completed = flight.fly(timeout, driver)
        except _Hang:
            driver.cell.completed = False
        driver.cell.wall_s = round(time.monotonic() - flight.t0, 1)
        driver.cell.restarts = len(flight.restarts)
        return driver.cell
    finally:
        if driver is not None and driver.cont_at is not None:
            try:
                os.kill(driver._proc().pid, signal.SIGCONT)
            except ProcessLookupError:
                pass
        flight.stop()


def run_matrix(moments: int = 20, seed: int = 1, tmp: str | Path | None = None, **kw) -> list[Cell]:
    out = []
    for i, (process, sig) in enumerate(CASES):
        sub = None if tmp is None else Path(tmp) / f"{process}-{signal.Signals(sig).name}"
        out.append(run_cell(process, sig, moments=moments, seed=seed + i, tmp=sub, **kw))
    return out


__all__ = ["run_cell", "run_matrix", "Cell", "Disturbance", "CASES"]
