"""The harness's child processes: free ports, this checkout first on the children's path,
and the stop that escalates from SIGINT to SIGTERM to SIGKILL."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys

from groundstation.harness.processes import REPO_ROOT, child_env, free_udp_port, spawn, stop_processes

# a child that says it is ready, then ignores the signals named in argv[1:] and sleeps
STUBBORN = ("import signal, sys, time\n"
            "for name in sys.argv[1:]:\n"
            "    signal.signal(getattr(signal, name), signal.SIG_IGN)\n"
            "print('ready', flush=True)\n"
            "time.sleep(60)\n")


def test_a_free_port_can_be_bound():
    port = free_udp_port()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", port))
        assert s.getsockname()[1] == port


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
    stop_processes([polite, None, deaf_to_int, deaf], timeout=5.0)   # each step's wait: room for a loaded machine
    assert polite.returncode != 0 and polite.returncode != -signal.SIGTERM     # SIGINT: KeyboardInterrupt
    assert deaf_to_int.returncode == -signal.SIGTERM
    assert deaf.returncode == -signal.SIGKILL
    for p in (polite, deaf_to_int, deaf):
        p.stdout.close()
