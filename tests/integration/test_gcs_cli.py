"""The groundstation CLI against the real plant and autopilot processes (free loopback ports).

Every command of ``groundstation`` is run through ``groundstation.cli.main`` as a user
would type it, each invocation opening its own ground-station socket on the port the
autopilot streams to. Waits are bounded; the processes are stopped at the end.
"""
from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from ftsitl.mavlink.mission import MissionItem, deg_to_e7, mavlink2  # noqa: E402
from groundstation.cli import main  # noqa: E402
from groundstation.harness.fleet import free_instances  # noqa: E402
from groundstation.harness.sitl import free_udp_port  # noqa: E402
from groundstation.harness.vehicle import STARTUP_S, SitlVehicle  # noqa: E402
from groundstation.link import Link, LinkTimeout, heartbeat_mode  # noqa: E402
from groundstation.mission import save_plan, save_wpl, square_mission  # noqa: E402
from groundstation.telemetry.tlog import read_tlog  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
HOME = (47.397742, 8.545594)


def make_vehicle(workdir, **kw) -> SitlVehicle:
    """The plugin's vehicle, not started (a module's, or one the test restarts)."""
    return SitlVehicle(workdir, die_with_parent=True, **kw)


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    v = make_vehicle(tmp_path_factory.mktemp("gcs_cli"), speed=4.0).start()
    yield v
    v.stop()


def gs(capsys, *argv) -> tuple[int, str, str]:
    """Run ``groundstation ARGV`` in process; (exit code, stdout, stderr)."""
    capsys.readouterr()
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def ok(capsys, *argv) -> str:
    rc, out, err = gs(capsys, *argv)
    assert rc == 0, f"groundstation {' '.join(map(str, argv))}: rc {rc}\n{out}\n{err}"
    return out


def fails(capsys, *argv) -> str:
    rc, out, err = gs(capsys, *argv)
    assert rc == 2, f"groundstation {' '.join(map(str, argv))} should fail: rc {rc}\n{out}\n{err}"
    assert err.startswith("groundstation: error: ") and err.count("\n") == 1, err
    return err


def wait_position(url, pred, timeout, what):
    """Until LOCAL_POSITION_NED satisfies pred(n, e, d); returns it."""
    with Link(url) as link:
        m = link.wait_for(lambda m: m.get_type() == "LOCAL_POSITION_NED" and pred(m.x, m.y, m.z), timeout,
                          raise_on_timeout=False)
    assert m is not None, f"vehicle never reached {what}"
    return m


def wait_heartbeat_state(url, pred, timeout, what):
    with Link(url) as link:
        m = link.wait_for(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and pred(m),
                          timeout, raise_on_timeout=False)
    assert m is not None, f"vehicle never {what}"
    return m


# ---------------------------------------------------------------------------- no vehicle needed
def test_unreachable_vehicle_is_one_line_naming_the_url(capsys):
    url = f"udpin:127.0.0.1:{free_udp_port()}"
    t0 = time.monotonic()
    err = fails(capsys, "--url", url, "arm", "--timeout", "0.5")
    assert f"no heartbeat from {url} within 0.5 s" in err
    err = fails(capsys, "param", "get", "MIS_TAKEOFF_ALT", "--url", url, "--timeout", "0.3")
    assert url in err
    assert time.monotonic() - t0 < 5


def test_bad_mission_file_names_line_and_field(capsys, tmp_path):
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.3\t8.5\t0\t1\n"
                   "1\t0\t3\t16\t0\t0\t0\t0\tnorth\t8.5\t5\t1\n")
    # the file is read before any connection is tried
    err = fails(capsys, "mission", "upload", bad, "--url", f"udpin:127.0.0.1:{free_udp_port()}", "--timeout", "0.2")
    assert "bad.waypoints:3: field LAT: 'north' is not a number" in err
    err = fails(capsys, "mission", "upload", tmp_path / "missing.plan")
    assert "missing.plan" in err and "No such file" in err


# ---------------------------------------------------------------------------- parameters
def test_param_get_set_list(capsys, vehicle):
    u = ("--url", vehicle.mavlink_url)
    assert "SYS_FAILURE_EN = 0 (INT32)" in ok(capsys, "param", "get", "SYS_FAILURE_EN", *u)
    assert "MIS_TAKEOFF_ALT = 3 (REAL32)" in ok(capsys, "param", "set", "MIS_TAKEOFF_ALT", 3, *u)
    err = fails(capsys, "param", "set", "MIS_TAKEOFF_ALT", 1000, *u)
    assert "kept 3 instead of 1000" in err and "outside" in err
    err = fails(capsys, "param", "set", "MIS_TAKEOFF_ALT", "nan", *u)
    assert "kept 3 instead of nan" in err
    err = fails(capsys, "param", "set", "SYS_FAILURE_EN", 0.5, *u)
    assert "not an integer" in err
    out = ok(capsys, "param", "list", "MIS_*", *u)
    assert "MIS_TAKEOFF_ALT" in out and "MIS_ACC_RAD" in out and "CTL_EST" not in out
    out = ok(capsys, "param", "list", *u)
    assert len(out.strip().splitlines()) > 50
    assert "no answer" in fails(capsys, "param", "get", "NO_SUCH_PARAM", *u)
    out = ok(capsys, "param", "list", "SIM_WIND*", "--plant", *u)
    assert "SIM_WIND_FORM" in out and "SIM_WIND_FX" in out
    assert "SIM_ROT1_EFF = 1" in ok(capsys, "param", "get", "SIM_ROT1_EFF", "--plant", *u)
    ok(capsys, "param", "set", "MIS_TAKEOFF_ALT", 2.5, *u)


# ---------------------------------------------------------------------------- missions
def test_mission_upload_download_clear(capsys, vehicle, tmp_path):
    u = ("--url", vehicle.mavlink_url)
    items = square_mission(6.0, 2.5, *HOME, 1.0)
    home = MissionItem(0, mavlink2.MAV_FRAME_GLOBAL, mavlink2.MAV_CMD_NAV_WAYPOINT, current=1,
                       x=deg_to_e7(HOME[0]), y=deg_to_e7(HOME[1]), z=488.0)
    wpl, plan = tmp_path / "square.waypoints", tmp_path / "square.plan"
    save_wpl(wpl, items, home)
    save_plan(plan, items[:4], home)
    assert "mission upload: 7 items accepted" in ok(capsys, "mission", "upload", wpl, *u)
    back = tmp_path / "back.plan"
    assert "7 items written" in ok(capsys, "mission", "download", back, *u)
    from groundstation.mission import load_plan
    _, got = load_plan(back)
    assert [(i.command, i.frame, i.x, i.y, i.z) for i in got] == [(i.command, i.frame, i.x, i.y, i.z) for i in items]
    out = ok(capsys, "mission", "download", *u)
    assert "7 items" in out and "NAV_TAKEOFF" in out and "NAV_LAND" in out
    assert "4 items accepted" in ok(capsys, "mission", "upload", plan, *u)
    # a bad item is refused with the vehicle's MAV_MISSION_RESULT and the mission is kept
    bad = tmp_path / "bad.waypoints"
    save_wpl(bad, [items[0], MissionItem(1, mavlink2.MAV_FRAME_MISSION, 31000)], home)
    err = fails(capsys, "mission", "upload", bad, *u)
    # the place in the file: line 1 the header, 2 the home row, 3 item 0, 4 item 1
    assert "bad.waypoints:4: item 1" in err and "MAV_MISSION_UNSUPPORTED" in err
    high = tmp_path / "high.waypoints"
    wp = next(i for i in items if i.command == mavlink2.MAV_CMD_NAV_WAYPOINT)
    save_wpl(high, [items[0], replace(wp, seq=1, z=50000.0)], home)
    err = fails(capsys, "mission", "upload", high, *u)
    assert "high.waypoints:4: item 1" in err and "MAV_MISSION_INVALID_PARAM7" in err
    assert "altitude / z 50000" in err and "height 50000.0 m above home is over the" in err
    # MAVProxy's trap: a waypoint at home level (a WPL file's home row sent as item 0)
    low = tmp_path / "low.waypoints"
    save_wpl(low, [items[0], replace(wp, seq=1, z=0.0)], home)
    err = fails(capsys, "mission", "upload", low, *u)
    assert "low.waypoints:4: item 1" in err and "into the ground" in err
    assert "4 items" in ok(capsys, "mission", "download", *u)
    assert "mission clear: done" in ok(capsys, "mission", "clear", *u)
    assert "0 items" in ok(capsys, "mission", "download", *u)


# ---------------------------------------------------------------------------- injection, wind
def test_failure_injection_and_wind(capsys, vehicle):
    u = ("--url", vehicle.mavlink_url)
    err = fails(capsys, "fail", "motor", 1, *u)
    assert "denied" in err and "failure injection off" in err
    ok(capsys, "param", "set", "SYS_FAILURE_EN", 1, *u)
    assert "fail motor 2 (effectiveness 0.6): ACCEPTED" in ok(capsys, "fail", "motor", 2, "--partial", 0.6, *u)
    assert "SIM_ROT2_EFF = 0.6" in ok(capsys, "param", "get", "SIM_ROT2_EFF", "--plant", *u)
    assert "restore motor 2: ACCEPTED" in ok(capsys, "restore", "motor", 2, *u)
    assert "SIM_ROT2_EFF = 1" in ok(capsys, "param", "get", "SIM_ROT2_EFF", "--plant", *u)
    assert "ACCEPTED" in ok(capsys, "fail", "motor", 3, "--partial", 0.9, "--to-plant", *u)
    assert "SIM_ROT3_EFF = 0.9" in ok(capsys, "param", "get", "SIM_ROT3_EFF", "--plant", *u)
    assert "ACCEPTED" in ok(capsys, "restore", "motor", 3, "--to-plant", *u)
    assert "effectiveness must be in [0, 1]" in fails(capsys, "fail", "motor", 2, "--partial", 1.5, *u)
    ok(capsys, "param", "set", "SYS_FAILURE_EN", 0, *u)
    # wind
    assert "constant force N 0.1 E -0.05 D 0" in ok(capsys, "wind", "set", 0.1, -0.05, 0, *u)
    assert "SIM_WIND_FORM = 1" in ok(capsys, "param", "get", "SIM_WIND_FORM", "--plant", *u)
    assert "SIM_WIND_FX = 0.1" in ok(capsys, "param", "get", "SIM_WIND_FX", "--plant", *u)
    assert "paper profile" in ok(capsys, "wind", "profile", "paper", *u)
    assert "SIM_WIND_FORM = 2" in ok(capsys, "param", "get", "SIM_WIND_FORM", "--plant", *u)
    assert "wind: off" in ok(capsys, "wind", "off", *u)
    assert "SIM_WIND_FORM = 0" in ok(capsys, "param", "get", "SIM_WIND_FORM", "--plant", *u)
    assert "wind: off" in ok(capsys, "wind", "profile", "off", *u)


# ---------------------------------------------------------------------------- flying
def test_flight_commands(capsys, vehicle):
    url = vehicle.mavlink_url
    u = ("--url", url)
    assert "not armed" in fails(capsys, "takeoff", 2, *u)
    assert "arm: ACCEPTED" in ok(capsys, "arm", *u)
    assert "takeoff to 2 m: ACCEPTED" in ok(capsys, "takeoff", 2, *u)
    wait_position(url, lambda n, e, d: d < -1.8, 20, "2 m up")
    assert "hold: ACCEPTED" in ok(capsys, "hold", *u)
    assert "mode AUTO.LOITER: ACCEPTED" in ok(capsys, "mode", "AUTO.LOITER", *u)
    assert "unknown mode 'CIRCLE'" in fails(capsys, "mode", "CIRCLE", *u)
    assert "denied" in fails(capsys, "mode", "MANUAL", *u)          # not a mode this vehicle flies
    assert "ACCEPTED" in ok(capsys, "goto", 1, 1, -2, *u)
    wait_position(url, lambda n, e, d: math.dist((n, e, d), (1, 1, -2)) < 0.3, 20, "the goto point")
    assert "OFFBOARD, arrived" in ok(capsys, "goto", 0, 0, -2.5, "--setpoint", *u)   # streamed until there
    wait_heartbeat_state(url, lambda m: heartbeat_mode(m) == "AUTO.LOITER", 20,
                         "Hold once the setpoints stopped (COM_OF_LOSS_T, as PX4)")
    wait_position(url, lambda n, e, d: math.dist((n, e, d), (0, 0, -2.5)) < 0.3, 20, "held at the setpoint")
    # a one-waypoint mission, started the way MAVSDK does it (DO_SET_MODE AUTO.MISSION)
    from groundstation.mission import format_wpl
    lat, lon = HOME[0] + math.degrees(1.0 / 6371000.0), HOME[1]
    wp = MissionItem(0, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink2.MAV_CMD_NAV_WAYPOINT,
                     x=deg_to_e7(lat), y=deg_to_e7(lon), z=2.5)
    f = vehicle.workdir / "one.waypoints"
    f.write_text(format_wpl([wp]))
    assert "1 items accepted" in ok(capsys, "mission", "upload", f, *u)
    assert "mode MISSION: ACCEPTED" in ok(capsys, "mode", "MISSION", *u)
    wait_position(url, lambda n, e, d: math.dist((n, e, d), (1, 0, -2.5)) < 0.35, 20, "the mission waypoint")
    # away again, then the mission flown once more with MAV_CMD_MISSION_START
    assert "ACCEPTED" in ok(capsys, "goto", -1, 0, -2.5, *u)
    wait_position(url, lambda n, e, d: math.dist((n, e, d), (-1, 0, -2.5)) < 0.3, 20, "the goto point")
    assert "mission start: ACCEPTED" in ok(capsys, "mission", "start", *u)
    wait_position(url, lambda n, e, d: math.dist((n, e, d), (1, 0, -2.5)) < 0.35, 20, "the waypoint again")
    # the live view, one frame
    out = ok(capsys, "connect", "--url", url, "--once", "--window", "1.0")
    assert "ARMED" in out and "position NED" in out and "FDD" in out and "msg/s" in out
    # home and down
    assert "rtl: ACCEPTED" in ok(capsys, "rtl", *u)                # returns home, lands, disarms
    wait_heartbeat_state(url, lambda m: not m.base_mode & 128, 60, "disarmed after the return")
    assert "not armed" in fails(capsys, "land", *u)
    assert "disarm: ACCEPTED" in ok(capsys, "disarm", *u)


def test_log_export_plot(capsys, vehicle, tmp_path):
    tlog = tmp_path / "rec.tlog"
    out = ok(capsys, "log", tlog, "--url", vehicle.mavlink_url, "--duration", 1.5)
    assert "packets" in out and tlog.stat().st_size > 1000
    types = {m.get_type() for _, m in read_tlog(tlog)}
    assert {"HEARTBEAT", "ATTITUDE", "LOCAL_POSITION_NED"} <= types
    mlog = mavutil.mavlink_connection(str(tlog))          # pymavlink reads it as a standard .tlog
    assert mlog.recv_match(type="ATTITUDE") is not None
    out = ok(capsys, "export", tlog, tmp_path / "csv")
    assert (tmp_path / "csv" / "ATTITUDE.csv").read_text().startswith("time_s,time_boot_ms,roll")
    out = ok(capsys, "plot", tlog, tmp_path / "rec.png")
    assert (tmp_path / "rec.png").stat().st_size > 10_000
    assert "tlog offset 0" in fails(capsys, "plot", tmp_path / "csv" / "ATTITUDE.csv", tmp_path / "x.png")


# ---------------------------------------------------------------------------- persistence, sitl
def test_params_survive_an_autopilot_restart(capsys, tmp_path):
    pfile = tmp_path / "params.json"
    v = make_vehicle(tmp_path, speed=2.0, params_file=str(pfile)).start()
    try:
        ok(capsys, "param", "set", "MIS_ACC_RAD", 0.45, "--url", v.mavlink_url)
    finally:
        v.stop()
    v2 = make_vehicle(tmp_path, speed=2.0, params_file=str(pfile))
    v2.start()
    try:
        assert "MIS_ACC_RAD = 0.45" in ok(capsys, "param", "get", "MIS_ACC_RAD", "--url", v2.mavlink_url)
    finally:
        v2.stop()


def _free_instance(count: int = 1) -> int:
    """The first of ``count`` instances whose PX4 ports are free now (skip if there is none)."""
    try:
        return free_instances(count)
    except LookupError as e:
        pytest.skip(str(e))


def _start_sitl(tmp_path, *argv) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "groundstation.cli", "sitl", *map(str, argv)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path,
                            start_new_session=True)


def _stop_sitl(proc: subprocess.Popen) -> tuple[str, str]:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()


def test_sitl_command_runs_until_ctrl_c(tmp_path):
    n = _free_instance()
    proc = _start_sitl(tmp_path, "--instance", n, "--speed", 2)
    hb = sysid = healthy = None
    try:
        with Link(f"udpin:127.0.0.1:{14540 + n}") as link:      # the MAVSDK port of instance n
            end = time.monotonic() + STARTUP_S
            while hb is None and time.monotonic() < end and proc.poll() is None:
                try:
                    hb = link.wait_heartbeat(0.5)
                except LinkTimeout:
                    pass
            sysid = link.target_system
            # running means stepping: the sensor data flows (the pre-arm bit of SYS_STATUS), so
            # the Ctrl-C below does not land in a cold numba compile of the first step
            prearm = mavlink2.MAV_SYS_STATUS_PREARM_CHECK
            healthy = hb is not None and link.wait_for(
                lambda m: m.get_type() == "SYS_STATUS" and m.onboard_control_sensors_health & prearm,
                max(1.0, end - time.monotonic()), raise_on_timeout=False)
    finally:
        out, err = _stop_sitl(proc)
    assert hb is not None, f"no heartbeat on 14540+{n} (rc {proc.returncode}):\n{out}\n{err[-3000:]}"
    assert healthy, f"no healthy sensors on 14540+{n}:\n{out}\n{err[-3000:]}"
    assert sysid == n + 1
    assert proc.returncode == 0, err
    assert f"udp 127.0.0.1:{14560 + n}" in out and "-> udp 127.0.0.1:14550" in out, out
    assert f"-> udp 127.0.0.1:{14540 + n}" in out and "stopped (plant 0, autopilot 0)" in out, out
    # the exit: the counters in words, no raw JSON; the children's lines relayed to stderr
    summary = out.split("stopped (plant 0, autopilot 0)")[1]
    assert "lockstep ticks" in summary and "control steps" in summary and "problems" in summary
    assert not [ln for ln in (out + err).splitlines() if ln.startswith("{")], out + err
    assert f"autopilot[{n}]: sysid {n + 1} compid 1" in err


def _children(pid: int) -> list[int]:
    """The pids whose parent is ``pid`` (Linux /proc)."""
    kids = []
    for d in Path("/proc").iterdir():
        try:
            if d.name.isdigit() and int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(d.name))
        except (OSError, IndexError, ValueError):
            pass
    return kids


def _gone(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return True
    return state == "Z"


def test_sitl_twice_fails_saying_why_and_a_hangup_stops_both(tmp_path):
    """Issue 15 item 5: a second ``sitl`` on the same instance fails before "started", in one
    line suggesting a free ``--instance``; SIGHUP (the terminal closed) stops the plant and
    the autopilot, and their ports are free again."""
    if not Path("/proc/self/stat").exists():
        pytest.skip("needs Linux /proc")
    n = _free_instance()
    first = _start_sitl(tmp_path, "--instance", n, "--speed", 2, "--no-zenoh")
    kids = []
    try:
        with Link(f"udpin:127.0.0.1:{14540 + n}") as link:      # up: its autopilot streams
            end = time.monotonic() + STARTUP_S
            while time.monotonic() < end and first.poll() is None:
                try:
                    link.wait_heartbeat(0.5)
                    break
                except LinkTimeout:
                    pass
        assert first.poll() is None, first.communicate()[1][-3000:]
        kids = _children(first.pid)
        assert len(kids) == 2, kids
        second = _start_sitl(tmp_path, "--instance", n, "--speed", 2, "--no-zenoh")
        out, err = second.communicate(timeout=60)
        assert second.returncode == 2 and out == "", out
        assert err.count("\n") == 1 and "Traceback" not in err, err
        assert err.startswith(f"groundstation: error: instance {n}: udp 127.0.0.1 ports ") and "in use" in err
        assert "--instance" in err and "(the plant)" in err
        first.send_signal(signal.SIGHUP)
        first.communicate(timeout=30)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
            first.communicate()
    assert first.returncode == 0
    end = time.monotonic() + 10
    while not all(_gone(k) for k in kids) and time.monotonic() < end:
        time.sleep(0.1)
    assert all(_gone(k) for k in kids), kids
    for port in (4560 + n, 14560 + n, 18570 + n, 14580 + n):     # all free again
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.bind(("127.0.0.1", port))


def _poll_all(links, seconds=0.05):
    """Read what the observers' sockets hold (none may fill up while another is waited on)."""
    for link in links:
        link.poll(seconds / len(links))


def test_sitl_count_3_one_gcs_port_commands_reach_the_vehicle_named(capsys, tmp_path):
    """groundstation sitl --count 3: three sysids on the one GCS port; vehicle 2 flies a mission
    while vehicle 3 takes off and loses a rotor; vehicle 1 stays on the ground. Progress is read
    in simulation time (the messages' time_boot_ms); the wall clock only bounds the waits."""
    n = _free_instance(3)
    gcs = free_udp_port()
    proc = _start_sitl(tmp_path, "--count", 3, "--instance", n, "--gcs-port", gcs, "--speed", 2, "--no-zenoh")
    one, two, three = n + 1, n + 2, n + 3
    observers = {}
    try:
        with Link(f"udpin:127.0.0.1:{gcs}", heartbeat_hz=0) as link:      # the one GCS port
            end = time.monotonic() + STARTUP_S
            while len({s for s, c in link.heartbeats if c == 1}) < 3 and time.monotonic() < end:
                link.poll(0.5)
                assert proc.poll() is None, _stop_sitl(proc)
            heard = sorted({s for s, c in link.heartbeats if c == 1})
        assert heard == [one, two, three]
        u = ("--url", f"udpin:127.0.0.1:{gcs}")
        # a command reaches only the vehicle named
        ok(capsys, "param", "set", "MIS_TAKEOFF_ALT", 2.0, "--sysid", three, *u)
        assert "MIS_TAKEOFF_ALT = 2 " in ok(capsys, "param", "get", "MIS_TAKEOFF_ALT", "--sysid", three, *u)
        default = ok(capsys, "param", "get", "MIS_TAKEOFF_ALT", "--sysid", one, *u)
        assert "MIS_TAKEOFF_ALT = 2 " not in default
        assert "say which with --sysid N" in fails(capsys, "arm", *u)
        # observers on each vehicle's own offboard port (14540 + i)
        for sysid in (one, two, three):
            observers[sysid] = Link(f"udpin:127.0.0.1:{14540 + sysid - 1}", target_system=sysid)
        wpl = tmp_path / "square.waypoints"
        save_wpl(wpl, square_mission(3.0, 2.0, *HOME, 1.5))
        assert "7 items accepted" in ok(capsys, "mission", "upload", wpl, "--sysid", two, *u)
        assert "0 items" in ok(capsys, "mission", "download", "--sysid", three, *u)
        events = []

        def note(m):
            if m.get_type() in ("MISSION_ITEM_REACHED", "STATUSTEXT"):
                events.append((m.get_srcSystem(), m.get_type(), getattr(m, "seq", None),
                               getattr(m, "text", "")))
        for link in observers.values():
            link.add_listener(note)
        ok(capsys, "param", "set", "SYS_FAILURE_EN", 1, "--sysid", three, *u)
        for sysid in (two, three):
            assert f"arm: ACCEPTED (vehicle {sysid})" in ok(capsys, "arm", "--sysid", sysid, *u)
        assert "mission start: ACCEPTED" in ok(capsys, "mission", "start", "--sysid", two, *u)
        assert f"takeoff: ACCEPTED (vehicle {three})" in ok(capsys, "takeoff", "--sysid", three, *u)
        end = time.monotonic() + 120
        while time.monotonic() < end:       # vehicle 3 up (truth of its own telemetry)
            _poll_all(observers.values())
            pos = observers[three].last.get("LOCAL_POSITION_NED")
            if pos is not None and pos.z < -1.5:
                break
        assert pos is not None and pos.z < -1.5, "vehicle 3 never climbed"
        assert "ACCEPTED" in ok(capsys, "fail", "motor", 1, "--sysid", three, *u)
        reached_last = lambda: (two, "MISSION_ITEM_REACHED", 5, "") in events       # noqa: E731
        lost = lambda: any(e[0] == three and "FDD: rotor 1 lost" in e[3] for e in events)   # noqa: E731
        end = time.monotonic() + 180
        while time.monotonic() < end and not (reached_last() and lost()):
            _poll_all(observers.values())
            assert proc.poll() is None, _stop_sitl(proc)
        assert lost(), f"vehicle 3's FDD said nothing: {events}"
        assert reached_last(), f"vehicle 2 did not fly its mission: {events}"
        reached = [e for e in events if e[1] == "MISSION_ITEM_REACHED"]
        assert {e[0] for e in reached} == {two}                       # only vehicle 2 has a mission
        assert not any("FDD" in e[3] and e[0] != three for e in events)   # only vehicle 3 lost a rotor
        hb1 = observers[one].heartbeat_of()
        assert not hb1.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED            # vehicle 1 untouched
        assert observers[one].last["LOCAL_POSITION_NED"].z > -0.2
    finally:
        for link in observers.values():
            link.close()
        out, err = _stop_sitl(proc)
    assert proc.returncode == 0, err[-3000:]
    assert "3 vehicles, instances" in out and out.count(f"-> udp 127.0.0.1:{gcs}") == 3
    assert f"vehicle {three}: plant 0, autopilot 0" in out
