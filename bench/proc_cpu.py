"""CPU time of processes and of their threads, from Linux /proc, for the benches.

A thread's CPU time is the first field of ``/proc/<pid>/task/<tid>/schedstat`` (ns on a CPU,
user + system) where the kernel has it, else ``utime + stime`` of its ``stat`` (clock ticks,
10 ms). Threads are grouped by name: ``main`` (the thread whose id is the process id, the
Python interpreter's loop), and zenoh's tokio runtimes by their names less the worker number
(``tx-0``, ``tx-1`` -> ``tx``; ``app``, ``acc``, ``net``, ``rx``), and the other Python
threads as ``python`` (zenoh's callback thread, a node's background saver).

A thread's wakes are its voluntary context switches (``/proc/<pid>/task/<tid>/status``): each
time it blocked (a wait, a sleep, a lock) and was woken again. Unlike CPU time, the count
hardly depends on the machine's other load, so it shows what a change saves on a shared
machine.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

_TICK_NS = 1e9 / os.sysconf("SC_CLK_TCK")
_WORKER = re.compile(r"-\d+$")


def _thread_ns(task: Path) -> int:
    try:
        return int((task / "schedstat").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        return int((int(fields[11]) + int(fields[12])) * _TICK_NS)


def _thread_wakes(task: Path) -> int:
    for line in (task / "status").read_text().splitlines():
        if line.startswith("voluntary_ctxt_switches:"):
            return int(line.split()[1])
    return 0


def thread_group(comm: str, tid: int, pid: int) -> str:
    """The group a thread's CPU time is added to (see the module docstring)."""
    return "main" if tid == pid else _WORKER.sub("", comm.strip()) or "?"


def thread_cpu_ns(pid: int) -> dict[int, tuple[str, int, int]]:
    """tid -> (group, CPU ns so far, wakes so far) of every live thread of ``pid`` ({} once
    it is gone)."""
    out = {}
    try:
        tasks = list(Path(f"/proc/{pid}/task").iterdir())
    except OSError:
        return out
    for task in tasks:
        try:
            tid = int(task.name)
            out[tid] = (thread_group((task / "comm").read_text(), tid, pid), _thread_ns(task),
                        _thread_wakes(task))
        except (OSError, ValueError):
            continue   # the thread ended meanwhile
    return out


class CpuMeter:
    """CPU time of named processes between :meth:`mark` calls, per process and thread group.

    ``pids``: name -> pid. :meth:`since` returns {name: {group: ns}} since the last mark, and
    :attr:`wakes` {name: {group: wakes}} (a thread that started meanwhile counts from 0; one
    that ended loses its time)."""

    def __init__(self, pids: dict[str, int]):
        self.pids = dict(pids)
        self.start = None
        self.wakes: dict[str, dict[str, int]] = {}

    def _now(self) -> dict:
        return {name: thread_cpu_ns(pid) for name, pid in self.pids.items()}

    def mark(self) -> None:
        self.start = self._now()

    def since(self) -> dict[str, dict[str, int]]:
        now = self._now()
        out: dict[str, dict[str, int]] = {}
        self.wakes = {}
        for name, threads in now.items():
            before = (self.start or {}).get(name, {})
            groups = out.setdefault(name, {})
            wakes = self.wakes.setdefault(name, {})
            for tid, (group, ns, n) in threads.items():
                _, ns0, n0 = before.get(tid, (group, 0, 0))
                groups[group] = groups.get(group, 0) + ns - ns0
                wakes[group] = wakes.get(group, 0) + n - n0
        return out


def per_step(counts: dict[str, dict[str, int]], steps: int,
             scale: float = 1.0) -> dict[str, dict[str, float]]:
    """{name: {group: count x scale per step}} of a :meth:`CpuMeter.since` result (scale 1e-3:
    us per step) or of :attr:`CpuMeter.wakes` over ``steps`` steps."""
    return {name: {g: n * scale / steps for g, n in groups.items()} for name, groups in counts.items()}
