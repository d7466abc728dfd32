"""groundstation/harness/fleet.py: ``groundstation sitl --count N``'s vehicles (PX4's instance
ports, one GCS port) and their supervision, with stand-in processes (a pair gone for good is
reported and the others fly on)."""
import argparse
import signal
import time

import pytest
from test_harness_sitl import Proc, _sitl

from groundstation.harness.fleet import free_instances
from groundstation.harness.sitl import Fleet, SitlError, check_count, run_sitl
from groundstation.link import Link


def test_the_vehicles_get_px4s_instance_ports_and_share_the_gcs_port(tmp_path):
    fleet = Fleet.of(3, first=4, gcs_port=40001, state_dir=tmp_path, speed=2.0)
    assert fleet.sysids == [5, 6, 7] and len(fleet) == 3
    a, b, c = fleet.sitls
    assert (a.sim_port, a.plant_port, c.sim_port, c.plant_port) == (4564, 14564, 4566, 14566)
    assert a.gcs_ports == [(40001, 18574), (14544, 14584)] and c.gcs_ports == [(40001, 18576), (14546, 14586)]
    assert {s.speed for s in fleet.sitls} == {2.0}
    assert [s.state_dir for s in fleet.sitls] == [tmp_path / f"vehicle{k}" for k in (5, 6, 7)]
    assert all(d.is_dir() for d in (tmp_path / "vehicle5", tmp_path / "vehicle7"))
    assert "--instance" in (cmd := b.autopilot_command()) and cmd[cmd.index("--instance") + 1] == "5"
    lines = fleet.endpoints()
    assert lines[0] == "vehicle sysid 5 (instance 4):"
    assert sum("-> udp 127.0.0.1:40001" in x for x in lines) == 3


def test_bad_counts_are_refused_saying_the_bound():
    assert check_count(8, 10) == 8
    for count, first, match in ((0, 0, "expected 1..64"), (65, 0, "expected 1..64"),
                                (3, 252, "the last instance 254 is above 253")):
        with pytest.raises(ValueError, match=match):
            check_count(count, first)
    with pytest.raises(ValueError, match="--gcs-port 70000: expected a UDP port"):
        Fleet.of(2, gcs_port=70000)
    with pytest.raises(ValueError, match="one vehicle's parameter file"):
        run_sitl(argparse.Namespace(speed=None, count=2, instance=0, params="p.json", airframe=None))


def test_a_pair_gone_for_good_does_not_take_the_others_down(tmp_path):
    fleet = Fleet([_sitl(tmp_path / str(k), instance=k) for k in range(3)])
    for s in fleet.sitls:
        s.plant, s.autopilot = Proc(), Proc()
    fleet.sitls[1].autopilot = Proc(-signal.SIGKILL)          # restarted, as for one vehicle
    (line,) = fleet.supervise(now=1.0)
    assert line.startswith("vehicle 2: the autopilot killed by SIGKILL; restarted")
    fleet.sitls[2].plant = Proc(0)                             # stopped by itself: that pair only
    (line,) = fleet.supervise(now=2.0)
    assert line.startswith("vehicle 3: the plant stopped (exit 0); not restarted, everything stopped")
    assert line.endswith("(that vehicle only; flying on: 1, 2)")
    assert fleet.sitls[2].spawned[-1] == ("stop", None)
    assert [s.sysid for s in fleet.live] == [1, 2] and fleet.supervise(now=3.0) == []
    assert "stop" not in [name for name, _ in fleet.sitls[0].spawned]
    for s in fleet.sitls[:2]:
        s.autopilot = Proc(1)
        s.max_restarts = 0
    with pytest.raises(SitlError, match=r"^all 3 vehicles stopped: vehicle 3: the plant stopped"):
        fleet.supervise(now=4.0)


def test_a_cold_kernel_cache_starts_the_first_pair_alone_until_its_autopilot_has_compiled(
        tmp_path, monkeypatch):
    import groundstation.harness.sitl as sitl_mod
    order = []
    fleet = Fleet([_sitl(tmp_path / str(k), instance=k) for k in range(3)])
    for s in fleet.sitls:
        s.start = (lambda s: lambda: order.append(s.sysid) or setattr(s, "autopilot", Proc()))(s)
    polls = []

    def port_bound(port):                     # the first autopilot binds its port at the third look
        polls.append((port, list(order)))
        return len(polls) >= 3
    monkeypatch.setattr(sitl_mod, "udp_port_bound", port_bound)
    monkeypatch.setattr(sitl_mod, "COMPILE_POLL_S", 0.0)
    monkeypatch.setattr(sitl_mod.kernel_cache, "is_warm", lambda: False)
    fleet.start()
    assert order == [1, 2, 3] and polls == [(2, [1])] * 3       # the others only after the bind
    monkeypatch.setattr(sitl_mod.kernel_cache, "is_warm", lambda: True)
    order.clear(), polls.clear()
    fleet.start()
    assert order == [1, 2, 3] and polls == []                   # warm: no wait
    monkeypatch.setattr(sitl_mod.kernel_cache, "is_warm", lambda: False)
    monkeypatch.setattr(sitl_mod, "udp_port_bound", lambda port: False)
    fleet.sitls[0].start = lambda: setattr(fleet.sitls[0], "autopilot", Proc(1)) or order.append(1)
    order.clear()
    t0 = time.monotonic()
    fleet.start(compile_wait_s=30.0)
    assert order == [1, 2, 3] and time.monotonic() - t0 < 5.0   # that autopilot died: no wait for it
    fleet.sitls[0].start = lambda: setattr(fleet.sitls[0], "autopilot", Proc()) or order.append(1)
    order.clear()
    t0 = time.monotonic()
    fleet.start(compile_wait_s=30.0, stopping=lambda: True)       # a signal came: no wait, no more
    assert order == [1] and time.monotonic() - t0 < 5.0
    assert fleet.compiles_first() and not Fleet(fleet.sitls[:1]).compiles_first()


def test_udp_port_bound_reads_the_kernels_table(loopback_udp):
    from groundstation.harness.processes import free_udp_port, udp_port_bound
    sock = loopback_udp()
    assert udp_port_bound(sock.getsockname()[1])
    assert not udp_port_bound(free_udp_port())
    assert not udp_port_bound(sock.getsockname()[1], tables=("/nonexistent",))


def test_one_vehicle_fails_as_before(tmp_path):
    fleet = Fleet([_sitl(tmp_path)])
    fleet.sitls[0].plant, fleet.sitls[0].autopilot = Proc(0), Proc()
    with pytest.raises(SitlError, match=r"^the plant stopped \(exit 0\); not restarted"):
        fleet.supervise(now=1.0)


def test_free_instances_finds_a_run_of_free_ports():
    first = free_instances(3)
    assert 20 <= first <= 252
    with pytest.raises(ValueError, match="expected 1..64"):
        free_instances(0)


def test_sitl_fleet_vehicles_share_one_port_and_commands_reach_the_one_named(sitl_fleet):
    fleet = sitl_fleet(2, speed=4.0)
    a, b = fleet
    assert len(fleet) == 2 and fleet.sysids == [a.sysid, b.sysid] and a.sysid != b.sysid
    assert fleet.vehicle(b.sysid) is b and fleet[0] is a
    with pytest.raises(KeyError, match="no vehicle with sysid 255"):
        fleet.vehicle(255)
    assert fleet.mavsdk_url == f"udpin://0.0.0.0:{fleet.port}" and fleet.port not in a.ports.values()
    with Link(fleet.mavlink_url, target_system=b.sysid) as link:          # the shared port
        end = time.monotonic() + 30
        while not {a.sysid, b.sysid} <= {s for s, c in link.heartbeats if c == 1} and time.monotonic() < end:
            link.poll(0.2)
        assert {s for s, c in link.heartbeats if c == 1} == {a.sysid, b.sysid}
        link.param_set("MIS_TAKEOFF_ALT", 2.25)                              # to b only
    assert b.gcs.param_get("MIS_TAKEOFF_ALT").value == 2.25
    assert a.gcs.param_get("MIS_TAKEOFF_ALT").value != 2.25
    with a.link() as own:                                                  # a's own port: a alone
        own.spin(0.5)
        assert {s for s, c in own.heartbeats if c == 1} == {a.sysid}
