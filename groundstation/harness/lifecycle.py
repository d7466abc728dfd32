"""The terminal side of ``groundstation sitl``: busy ports, the children's output, the exit.

* :func:`busy_ports` / :func:`free_instance`: before anything starts, the UDP ports a vehicle
  instance would bind that another process holds (a second ``groundstation sitl``, PX4 SITL),
  and the next instance whose ports are all free; :func:`busy_message` is the one line that
  says so and suggests ``--instance N``.
* :class:`LogRelay`: the children write their stderr to log files (so a dead child's last
  lines can be quoted); the relay prints the new whole lines to the terminal and keeps the
  counters line each node prints as JSON when it stops (:func:`ftsitl.node.run_report`).
* :func:`exit_summary`: those counters in words, one line per process, then the problems
  counted (none: "no errors counted").
* :func:`detach_output`: after SIGHUP (the terminal closed) stdout and stderr go to
  ``/dev/null``, so the orderly stop that follows cannot fail on a dead terminal.

Wall times here are the processes' own counters (``wall_s``), for the user to read only.
"""
from __future__ import annotations

import json
import os
import socket
from pathlib import Path
from typing import Callable, Iterable

STATS_KEYS = {"plant_stats": "plant", "autopilot_stats": "autopilot"}
"""The JSON counters line of each node (its key) and the process it belongs to."""

PROBLEM_COUNTERS = ("bad_datagrams", "truncated", "bad_frames", "handler_errors", "rate_limited", "refused",
                    "plant_refused", "peers_refused", "auth_refused", "stale_samples", "stale_actuators",
                    "foreign", "foreign_actuators", "bad_sensor_sets", "param_file_failures", "stalls_0_5s")
"""Counters that mean something went wrong (or was refused) when they are not zero."""


def busy_ports(ports: Iterable[tuple[int, str]], host: str = "127.0.0.1") -> list[tuple[int, str]]:
    """Those of ``ports`` ((UDP port, what binds it)) that cannot be bound on ``host`` now."""
    busy = []
    for port, what in ports:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind((host, port))
            except OSError:
                busy.append((port, what))
    return busy


def free_instance(ports_of: Callable[[int], list[tuple[int, str]]], after: int, host: str = "127.0.0.1",
                  last: int = 254) -> int | None:
    """The first instance after ``after`` whose ports (``ports_of(instance)``) are all free."""
    for i in range(after + 1, last + 1):
        if not busy_ports(ports_of(i), host):
            return i
    return None


def busy_message(instance: int, busy: list[tuple[int, str]], host: str, suggestion: int | None) -> str:
    """One line: which ports of ``instance`` are taken and which ``--instance`` would start."""
    taken = ", ".join(f"{port} ({what})" for port, what in busy)
    hint = (f"; start this one with --instance {suggestion}" if suggestion is not None
            else "; no free instance found")
    return (f"instance {instance}: udp {host} port{'s' if len(busy) > 1 else ''} {taken} already in use "
            f"(another groundstation sitl or PX4 SITL runs this instance?){hint}")


class LogRelay:
    """Follows log files (each given a label): :meth:`lines` returns the whole lines written
    since the last call, and keeps aside each JSON counters line (:data:`STATS_KEYS`) in
    :attr:`stats` (the latest per process) instead of returning it."""

    def __init__(self, paths: Iterable[str | Path]):
        self.paths = [Path(p) for p in paths]
        self._offsets = {p: 0 for p in self.paths}
        self.stats: dict[str, dict] = {}

    def lines(self) -> list[str]:
        out = []
        for path in self.paths:
            try:
                with open(path, "rb") as f:
                    f.seek(self._offsets[path])
                    data = f.read()
            except OSError:
                continue
            end = data.rfind(b"\n") + 1           # a line still being written waits for its end
            self._offsets[path] += end
            for raw in data[:end].decode(errors="replace").splitlines():
                if not self._stats_line(raw):
                    out.append(raw)
        return out

    def _stats_line(self, line: str) -> bool:
        if not line.startswith('{"'):
            return False
        try:
            doc = json.loads(line)
        except ValueError:
            return False
        if not isinstance(doc, dict) or len(doc) != 1 or next(iter(doc)) not in STATS_KEYS:
            return False
        key, stats = next(iter(doc.items()))
        self.stats[STATS_KEYS[key]] = stats if isinstance(stats, dict) else {}
        return True


def exit_summary(stats: dict[str, dict], restarts: dict[str, int] | None = None) -> list[str]:
    """The nodes' counters (``{"plant": {...}, "autopilot": {...}}``) in words: one line per
    process that reported, then one line of the problem counters that are not zero."""
    restarts = restarts or {}
    lines = []
    plant, ap = stats.get("plant"), stats.get("autopilot")
    if plant is not None:
        crash = f"crashed ({plant.get('crash_reason')})" if plant.get("crashed") else "not crashed"
        lines.append(f"plant      {plant.get('wall_s', 0):.1f} s running, {plant.get('ticks', 0)} lockstep "
                     f"ticks, {plant.get('commands', 0)} commands, {plant.get('param_sets', 0)} parameter "
                     f"sets, {crash}{_restarted(restarts.get('plant', 0))}")
    if ap is not None:
        lines.append(f"autopilot  {ap.get('wall_s', 0):.1f} s flying, {ap.get('sensor_steps', 0)} control "
                     f"steps, commands {ap.get('cmd_accepted', 0)} accepted / {ap.get('cmd_denied', 0)} "
                     f"denied, {ap.get('param_commits', 0)} parameter changes saved"
                     f"{_restarted(restarts.get('autopilot', 0))}")
    problems = [f"{name} {key.replace('_', ' ')} {value}" for name, s in (("plant", plant), ("autopilot", ap))
                if s for key in PROBLEM_COUNTERS if isinstance(value := s.get(key), (int, float)) and value]
    if lines:
        lines.append("problems   " + (", ".join(problems) if problems else "no errors counted"))
    return lines


def _restarted(n: int) -> str:
    return f", restarted {n} time{'s' if n != 1 else ''}" if n else ""


def detach_output() -> None:
    """Point stdout and stderr (the file descriptors and Python's streams) at /dev/null."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in (1, 2):
            try:
                os.dup2(devnull, fd)
            except OSError:
                pass
    finally:
        os.close(devnull)


__all__ = ["LogRelay", "PROBLEM_COUNTERS", "STATS_KEYS", "busy_message", "busy_ports", "detach_output",
           "exit_summary", "free_instance"]
