"""The harness's child processes: free ports, this checkout first on the children's path,
and the stop that escalates from SIGINT to SIGTERM to SIGKILL."""
from __future__ import annotations

import multiprocessing
import os
import signal
import socket
import subprocess
import sys

import pytest

from groundstation.harness import processes
from groundstation.harness.processes import REPO_ROOT, child_env, free_udp_port, spawn, stop_processes

# a child that says it is ready, then ignores the signals named in argv[1:] and sleeps
# (SIGINT raises KeyboardInterrupt first, also when this session inherited it ignored: a shell
# without job control starts background commands so)
STUBBORN = ("import signal, sys, time\n"
            "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
            "for name in sys.argv[1:]:\n"
            "    signal.signal(getattr(signal, name), signal.SIG_IGN)\n"
            "print('ready', flush=True)\n"
            "time.sleep(60)\n")


def test_a_free_port_can_be_bound():
    port = free_udp_port()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", port))
        assert s.getsockname()[1] == port


def test_port_pool_lies_below_the_ephemeral_range_one_slice_per_xdist_worker(tmp_path):
    # a port the kernel could hand to a bind(0) (a link on port 0) while another test's
    # process streams to it once made a vehicle hear a stranger; the pool is below that range
    ranges = tmp_path / "ip_local_port_range"
    ranges.write_text("32768\t60999\n")
    alone = processes._port_pool(str(ranges), env={})
    assert alone == (32768 - processes.POOL_SPAN, 32768)
    w0, w1 = (processes._port_pool(str(ranges), env={"PYTEST_XDIST_WORKER": f"gw{i}",
                                                       "PYTEST_XDIST_WORKER_COUNT": "2"}) for i in (0, 1))
    assert w0[0] == alone[0] and w0[1] == w1[0] and w1[1] == alone[1]
    ranges.write_text("1050 60999\n")                          # no room above 1024: bind(0)
    assert processes._port_pool(str(ranges), env={}) is None
    ranges.write_text("garbage\n")
    assert processes._port_pool(str(ranges), env={}) is None
    assert processes._port_pool(str(tmp_path / "missing"), env={}) is None


def _pid_and_port():
    return os.getpid(), free_udp_port()


def test_free_ports_come_from_the_pool_skip_bound_ones_and_do_not_repeat_soon(monkeypatch):
    pool = processes._port_pool()
    if pool is None:
        pytest.skip("no ephemeral range to read here (not Linux): free_udp_port is bind(0)")
    lo, hi = pool
    got = [free_udp_port() for _ in range(40)]
    assert all(lo <= p < hi for p in got) and len(set(got)) == len(got)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as held:   # the next candidate, taken
        nxt = processes._pool_next[0]
        held.bind(("127.0.0.1", nxt))
        assert free_udp_port() != nxt
    # a forked child (a campaign's worker) starts its own walk instead of repeating ours
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(1) as child:
        child_pid, theirs = child.apply(_pid_and_port)
    start = lo + (child_pid * 7919) % (hi - lo)
    assert (theirs - start) % (hi - lo) < 8       # its own start (or just after, if that was bound)
    monkeypatch.setattr(processes, "_port_pool", lambda: None)     # the fallback: bind(0)
    port = free_udp_port()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", port))


def test_children_run_this_checkout(monkeypatch, tmp_path):
    monkeypatch.setenv("PYTHONPATH", "/elsewhere")
    assert child_env()["PYTHONPATH"].split(os.pathsep) == [str(REPO_ROOT), "/elsewhere"]
    monkeypatch.delenv("PYTHONPATH")
    assert child_env()["PYTHONPATH"] == str(REPO_ROOT)
    check = ("import os, sys, groundstation\n"
             f"ours = groundstation.__file__.startswith({str(REPO_ROOT)!r} + os.sep)\n"
             "sys.exit(0 if ours and os.getsid(0) == os.getpid() else 1)\n")   # this checkout, own session
    with open(os.devnull, "w") as err:
        assert spawn([sys.executable, "-c", check], err, cwd=tmp_path).wait(timeout=30) == 0


def _stubborn(*ignored):
    p = subprocess.Popen([sys.executable, "-c", STUBBORN, *ignored], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline() == "ready\n"
    return p


def test_stop_escalates_to_what_ends_each_process():
    polite, deaf_to_int, deaf = _stubborn(), _stubborn("SIGINT"), _stubborn("SIGINT", "SIGTERM")
    # each step's wait: room for a loaded machine
    stop_processes([polite, None, deaf_to_int, deaf], timeout=5.0)
    assert polite.returncode != 0 and polite.returncode != -signal.SIGTERM     # SIGINT: KeyboardInterrupt
    assert deaf_to_int.returncode == -signal.SIGTERM
    assert deaf.returncode == -signal.SIGKILL
    for p in (polite, deaf_to_int, deaf):
        p.stdout.close()
