"""Child processes of the harness (the plant and the autopilot): free ports, start, stop.

Shared by :mod:`.sitl` (``groundstation sitl``, the demo, the integration tests) and
:mod:`.scenario.udp` (the lockstep scenario runner). Every wait is bounded.
"""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import IO, Iterable

REPO_ROOT = Path(__file__).resolve().parents[2]
STOP_WAIT_S = 5.0
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGKILL)

# Run as ``python -c DIE_WITH_PARENT PARENT_PID CMD...``: on Linux, ask the kernel for SIGTERM
# when the parent (the thread that started us) dies (prctl PR_SET_PDEATHSIG = 1), give up
# if it is already gone, then become CMD (the setting survives the exec). Elsewhere: just
# become CMD. No import beyond the standard library, no thread, no preexec_fn.
DIE_WITH_PARENT = (
    "import ctypes, os, signal, sys\n"
    "if sys.platform.startswith('linux'):\n"
    "    ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)\n"
    "    if os.getppid() != int(sys.argv[1]):\n"
    "        sys.exit(1)\n"
    "os.execvp(sys.argv[2], sys.argv[2:])\n")


EPHEMERAL_RANGE_FILE = "/proc/sys/net/ipv4/ip_local_port_range"
POOL_SPAN = 16384          # ports below the kernel's ephemeral range that free_udp_port hands out
_pool_next: list[int] = []     # [next candidate in this process's slice, the pid it is for]
_pool_lock = threading.Lock()


def _port_pool(range_file: str = EPHEMERAL_RANGE_FILE, env=os.environ) -> tuple[int, int] | None:
    """The ports ``free_udp_port`` picks from, as [lo, hi): this process's slice of the
    ``POOL_SPAN`` ports just below the kernel's ephemeral range (Linux), one slice per
    pytest-xdist worker (``PYTEST_XDIST_WORKER`` gwN of ``PYTEST_XDIST_WORKER_COUNT``).
    None where the range cannot be read or leaves no room above 1024."""
    try:
        with open(range_file) as f:
            ephemeral_lo = int(f.read().split()[0])
    except (OSError, ValueError, IndexError):
        return None
    lo, hi = max(1024, ephemeral_lo - POOL_SPAN), ephemeral_lo
    worker, count = env.get("PYTEST_XDIST_WORKER", ""), env.get("PYTEST_XDIST_WORKER_COUNT", "")
    if worker.startswith("gw") and worker[2:].isdigit() and count.isdigit() and int(count) > int(worker[2:]):
        size = (hi - lo) // int(count)
        lo, hi = lo + int(worker[2:]) * size, lo + (int(worker[2:]) + 1) * size
    return (lo, hi) if hi - lo >= 64 else None


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port nobody uses right now on ``host``: bound, read and released.

    Where the kernel's ephemeral range is known (Linux), the port comes from below it, so
    that no ``bind(0)`` (a link on port 0, a client socket) can be handed it while a process
    is already told to stream there, and from a slice of its own per pytest-xdist worker.
    The slice is walked in turn from a start drawn from the pid, so a port given out and
    released is not given out again by this process until the slice wraps. Elsewhere:
    ``bind(0)``."""
    pool = _port_pool()
    if pool is None:
        return _bind_and_release(host, 0)
    lo, hi = pool
    with _pool_lock:
        pid = os.getpid()
        if not _pool_next or not lo <= _pool_next[0] < hi or _pool_next[1] != pid:
            # a fresh start for each process (a forked child does not walk its parent's ports)
            _pool_next[:] = [lo + (pid * 7919) % (hi - lo), pid]
        for _ in range(hi - lo):
            port = _pool_next[0]
            _pool_next[0] = lo + (port + 1 - lo) % (hi - lo)
            try:
                return _bind_and_release(host, port)
            except OSError:
                continue
    return _bind_and_release(host, 0)


def _bind_and_release(host: str, port: int) -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, port))
        return s.getsockname()[1]


def udp_port_bound(port: int, tables=("/proc/net/udp", "/proc/net/udp6")) -> bool:
    """Whether a socket of this machine is bound to UDP ``port`` (any address), read from the
    kernel's tables (Linux), without binding it ourselves: a probe that bound it would race the
    process about to. False where the tables cannot be read."""
    want = f":{int(port):04X}"
    for table in tables:
        try:
            with open(table) as f:
                next(f, None)                         # the header
                for line in f:
                    fields = line.split(None, 2)
                    if len(fields) > 1 and fields[1].endswith(want):
                        return True
        except OSError:
            continue
    return False


def child_env() -> dict[str, str]:
    """Our environment with this checkout first on PYTHONPATH, so that ``python -m
    sitl_plant.cli`` / ``autopilot.cli`` run this checkout's code."""
    env = dict(os.environ)
    rest = [env["PYTHONPATH"]] if env.get("PYTHONPATH") else []
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT)] + rest)
    return env


def spawn(cmd: list[str], stderr: IO | None = None, cwd: str | Path | None = None, *,
          die_with_parent: bool = False) -> subprocess.Popen:
    """Start ``cmd`` in its own session (a Ctrl-C in the terminal reaches us only, and we stop
    the children in order), stdin and stdout closed, stderr to ``stderr`` (None: ours).

    ``die_with_parent``: the child gets SIGTERM when this process dies without stopping it
    (SIGKILL, ``os._exit``; Linux, through :data:`DIE_WITH_PARENT`). The kernel sends it
    when the *thread* that called ``spawn`` ends, so only for children started by a thread
    that lives as long as they should (the test session's main thread)."""
    if die_with_parent:
        cmd = [sys.executable, "-c", DIE_WITH_PARENT, str(os.getpid()), *cmd]
    return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=stderr,
                            env=child_env(), cwd=str(cwd) if cwd is not None else None,
                            start_new_session=True)


def stop_processes(procs: Iterable[subprocess.Popen | None], timeout: float = STOP_WAIT_S) -> None:
    """SIGINT, then SIGTERM, then SIGKILL to those still running, each followed by a wait of
    at most ``timeout`` s for all of them."""
    procs = [p for p in procs if p is not None]
    for sig in STOP_SIGNALS:
        alive = [p for p in procs if p.poll() is None]
        if not alive:
            return
        for p in alive:
            try:
                p.send_signal(sig)
            except ProcessLookupError:
                pass
        end = time.monotonic() + timeout
        for p in alive:
            try:
                p.wait(timeout=max(0.05, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass


__all__ = ["DIE_WITH_PARENT", "REPO_ROOT", "STOP_WAIT_S", "free_udp_port", "child_env", "spawn",
           "stop_processes"]
