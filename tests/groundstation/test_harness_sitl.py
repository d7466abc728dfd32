"""groundstation/harness/sitl.py: ``groundstation sitl``'s supervision, with stand-in processes
(a dead child is started again with its state; one that stopped by itself or died too often
stops everything with a line saying which and why), and its zenoh side (the router the
vehicles connect to, the vehicles' options; loopback endpoints on ports picked free at run
time only)."""
import argparse
import signal
import socket

import pytest

from ftsitl.topics.bus import ZenohSpec, open_session
from groundstation.harness.sitl import Sitl, SitlError, exit_reason, open_router


class Proc:
    def __init__(self, code=None):
        self.returncode = code
        self.pid = 1

    def poll(self):
        return self.returncode


def _sitl(tmp_path, **kw):
    s = Sitl(plant_port=1, sim_port=2, gcs_ports=[(3, 0)], state_dir=tmp_path, **kw)
    s.spawned = []

    def spawn(cmd, name, log):
        s.spawned.append((name, cmd))
        return Proc()
    s._spawn = spawn
    s.stop = lambda timeout=0: s.spawned.append(("stop", None)) or {}
    return s


def test_exit_reasons():
    assert exit_reason(-signal.SIGKILL) == "killed by SIGKILL" and exit_reason(0) == "stopped (exit 0)"
    assert exit_reason(3) == "exited with code 3"


def test_a_dead_child_is_restarted_with_its_state(tmp_path):
    s = _sitl(tmp_path)
    s.plant, s.autopilot = Proc(), Proc(-signal.SIGKILL)
    (line,) = s.supervise(now=10.0)
    assert line.startswith("the autopilot killed by SIGKILL; restarted (1 of 5") and "saved state" in line
    name, cmd = s.spawned[0]
    assert name == "autopilot" and "--params" in cmd and str(tmp_path / "params.json") in cmd
    s.plant = Proc(-signal.SIGSEGV)
    s.supervise(now=11.0)
    name, cmd = s.spawned[1]
    assert name == "plant" and str(tmp_path / "plant.checkpoint") in cmd
    assert s.supervise(now=12.0) == []                     # both running


def test_stopped_or_dying_too_often_ends_it_saying_why(tmp_path):
    s = _sitl(tmp_path, max_restarts=2)
    s.plant = Proc()
    for t in (0.0, 1.0):
        s.autopilot = Proc(1)
        s.supervise(now=t)
    s.autopilot = Proc(1)
    with pytest.raises(SitlError, match=r"^the autopilot exited with code 1, 2 restarts in 60 s already; "
                                         r"not restarted, everything stopped"):
        s.supervise(now=2.0)
    assert s.spawned[-1] == ("stop", None)
    s.autopilot = Proc(1)
    assert s.supervise(now=100.0)                           # a minute later it may die again
    s.plant = Proc(0)
    with pytest.raises(SitlError, match=r"^the plant stopped \(exit 0\); not restarted"):
        s.supervise(now=101.0)


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def args(**kw):
    base = dict(no_zenoh=False, zenoh_listen=[], zenoh_connect=[], zenoh_config=None)
    base.update(kw)
    return argparse.Namespace(**base)


def test_no_zenoh():
    assert open_router(args(no_zenoh=True, zenoh_listen=[free_endpoint()])) == (None, None)


def test_the_router_listens_and_the_vehicles_connect_there(capsys):
    ep = free_endpoint()
    router, vehicles = open_router(args(zenoh_listen=[ep]))
    try:
        assert router is not None
        assert vehicles == ZenohSpec("peer", connect=(ep,), use_env=False)
        client = open_session(ZenohSpec("client", connect=(ep,)))   # it is there
        client.close()
        again, vehicles2 = open_router(args(zenoh_listen=[ep]))     # the port is taken
        assert again is None and vehicles2 == vehicles
        assert "zenoh router not started" in capsys.readouterr().out
    finally:
        router.close()


def test_sitl_passes_the_session_to_both_processes():
    spec = ZenohSpec("peer", connect=("tcp/127.0.0.1:1234",))
    s = Sitl(zenoh=spec, plant_port=1, sim_port=2, gcs_ports=[(3, 0)])
    for cmd in (s.plant_command(), s.autopilot_command()):
        i = cmd.index("--zenoh-connect")
        assert cmd[i + 1] == "tcp/127.0.0.1:1234"
    assert "--zenoh-connect" not in Sitl(plant_port=1, sim_port=2, gcs_ports=[(3, 0)]).plant_command()
