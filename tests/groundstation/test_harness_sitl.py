"""``groundstation sitl``'s supervision (groundstation/harness/sitl.py), with stand-in processes:
a dead child is started again (with its state), one that stopped by itself or died too often
stops everything with a line saying which and why."""
import signal

import pytest

from groundstation.harness.sitl import Sitl, SitlError, exit_reason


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
