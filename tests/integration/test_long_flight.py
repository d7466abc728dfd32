"""A long live flight with everything attached (issue 15, the must-show): fly, lose a rotor,
land, reboot, fly again, crash, reboot, fly a mission, on the real plant and autopilot
processes in lockstep, faster than real time. Attached throughout:

* a logger: ``groundstation log`` (its own process) on a ground-station link of its own;
* stock MAVProxy on another link: it fetches the parameters, reads and sets a SIM_* one of
  the plant through the autopilot's component (its default target), uploads the mission with
  ``wp load`` of a QGC WPL file, and relays to a TCP port (``--out tcpin:``), where the CLI
  reaches the vehicle with a ``tcp:`` URL (the vehicle itself serves UDP only, as PX4 SITL);
* two command clients on the autopilot's GCS port as peers: the CLI (``groundstation ARGS``,
  each run its own socket) and a long-lived link sending commands through
  :mod:`groundstation.commands`;
* the vehicle's own observer link (:class:`groundstation.harness.vehicle.SitlVehicle`), which
  reads the plant's ground truth.

What the logger must hold is what the vehicle says it sent: the autopilot counts every
STATUSTEXT and MISSION_ITEM_REACHED it broadcasts (``sent_statustext``, ``sent_item_reached``
in its counters line). The tlog holds that many of each, and the autopilot's messages on the
logger's link have no gap from sequence number 0 on (answers go to whoever asked, on their
link, so the logger's link carries only broadcasts). Every wait is bounded; nothing is
asserted on the wall clock.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from gs_cli import gs, ok  # noqa: E402
from mavproxy_session import MAVPROXY_FOUND, MavProxy, wpl_file  # noqa: E402

from ftsitl.mavlink.text import StatusTextAssembler  # noqa: E402
from groundstation import commands  # noqa: E402
from groundstation.harness.processes import REPO_ROOT, free_udp_port  # noqa: E402
from groundstation.harness.vehicle import SitlVehicle  # noqa: E402
from groundstation.link import CommandError, Link, is_armed  # noqa: E402
from groundstation.telemetry.tlog import read_tlog  # noqa: E402

if not MAVPROXY_FOUND:
    pytest.skip("MAVProxy (mavproxy.py) is not installed", allow_module_level=True)

SPEED = 5.0          # lockstep at 5x real time (the command clients and MAVProxy wait in wall time)


class Flight:
    """The vehicle, its observer and the clients of one test."""

    def __init__(self, vehicle: SitlVehicle, peer_url: str, mavproxy: MavProxy):
        self.v = vehicle
        self.peer = ("--url", peer_url, "--timeout", "10")
        self.mp = mavproxy

    def height(self) -> float:
        return self.v.truth().height_m

    def armed(self) -> bool:
        self.v.gcs.spin(0.1)
        hb = self.v.gcs.heartbeat_of()
        return hb is not None and is_armed(hb)

    def until(self, pred, what: str, timeout: float = 60.0) -> None:
        """``pred`` within ``timeout`` x SPEED s of simulation time (``timeout`` wall s on an
        idle machine; SitlVehicle.wait_until), or the test fails."""
        if not self.v.wait_until(pred, timeout * SPEED, hang_s=max(600.0, 10 * timeout)):
            pytest.fail(f"not within {timeout * SPEED:g} s of simulation time (at {self.v.sim_time():.1f} s): "
                        f"{what}\n{self.v.logs()}\nMAVProxy:\n{self.mp.text()[-2000:]}")

    def text(self, start: str, since: float, timeout: float = 30.0) -> None:
        st = self.v.gcs.wait_statustext(lambda s: s.text.startswith(start), timeout, since=since)
        assert st is not None, f"no STATUSTEXT {start!r}\n{self.v.logs()}"


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _counters(log: Path) -> dict:
    for line in reversed(log.read_text().splitlines()):
        if line.startswith('{"autopilot_stats"'):
            return json.loads(line)["autopilot_stats"]
    raise AssertionError(f"no counters in {log}")


def test_a_long_live_flight_with_a_logger_two_clients_and_mavproxy(capsys, tmp_path):
    logger_port, peer_port, mp_port = free_udp_port(), free_udp_port(), free_udp_port()
    tcp_port = free_tcp_port()
    v = SitlVehicle(tmp_path / "vehicle", speed=SPEED, die_with_parent=True)
    v.sitl.gcs_ports += [(0, peer_port), (logger_port, 0), (mp_port, 0)]   # the clients', logger, MAVProxy
    tlog = tmp_path / "logger.tlog"
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    logger = subprocess.Popen([sys.executable, "-m", "groundstation.cli", "log", str(tlog), "--url",
                               f"udpin:127.0.0.1:{logger_port}", "--timeout", "300"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                              start_new_session=True)
    mp = MavProxy(f"udpin:127.0.0.1:{mp_port}", tmp_path, outs=[f"tcpin:127.0.0.1:{tcp_port}"])
    client_b = None
    try:
        time.sleep(1.0)                        # the logger's socket is bound before the vehicle starts
        assert logger.poll() is None, logger.communicate()[0]
        v.start()
        client_b = Link(f"udpout:127.0.0.1:{peer_port}", target_system=v.sysid)
        client_b.wait_heartbeat(10)
        f = Flight(v, f"udpout:127.0.0.1:{peer_port}", mp)
        obs = v.gcs
        # fly, lose rotor 2, land on three
        ok(capsys, "param", "set", "SYS_FAILURE_EN", 1, *f.peer)
        ok(capsys, "arm", *f.peer)
        commands.takeoff(client_b, 2.5)
        f.until(lambda: f.height() > 2.2, "2.5 m up")
        t0 = obs.clock()
        ok(capsys, "fail", "motor", 2, *f.peer)
        f.text("FDD: rotor 2 lost", t0)
        commands.land(client_b)
        f.until(lambda: f.height() < 0.05 and not f.armed(), "landed on three rotors, disarmed", 90)
        # repair, reboot, fly again on four
        commands.inject_motor(client_b, 2, restore=True)
        t0 = obs.clock()
        assert "reboot: ACCEPTED" in ok(capsys, "reboot", *f.peer)
        f.text("Rebooted", t0)
        f.until(lambda: gs(capsys, "arm", *f.peer)[0] == 0, "armed again after the reboot", 30)
        ok(capsys, "takeoff", 2.0, *f.peer)
        f.until(lambda: f.height() > 1.8, "2 m up on four rotors")
        # crash: all rotors off in the air; a reboot puts it back on the ground at home
        t0 = obs.clock()
        commands.inject_motor(client_b, 0)
        f.until(lambda: any("crashed" in s.text for s in obs.statustexts if s.time >= t0) and not f.armed(),
                "crashed and disarmed")
        with pytest.raises(CommandError):
            commands.arm(client_b)                           # refused: crashed
        t0 = obs.clock()
        commands.reboot(client_b)
        f.text("Plant: rebooted", t0)
        f.until(lambda: f.height() < 0.05, "back on the ground at home")
        # a plant parameter with MAVProxy's param module as it is (target component 1)
        tc = v.sim_param("SIM_WIND_TURB_TC") + 1.5          # a new value (no effect: no turbulence)
        mp.send("param fetch SIM_WIND_TURB_TC")
        f.until(lambda: "SIM_WIND_TURB_TC = " in mp.text(), "MAVProxy read SIM_WIND_TURB_TC", 15)
        mp.send(f"param set SIM_WIND_TURB_TC {tc:g}")
        f.until(lambda: abs(v.sim_param("SIM_WIND_TURB_TC") - tc) < 1e-4, "the plant took the new value", 15)
        assert "Unable to find parameter" not in mp.text()
        # a mission, uploaded by MAVProxy, started by the CLI
        mp.send(f"wp load {wpl_file(tmp_path / 'square.waypoints')}")
        f.until(lambda: [i.command for i in obs.mission_download()] == [16, 22, 16, 16, 21],
                "the mission uploaded by MAVProxy", 30)
        f.until(lambda: gs(capsys, "arm", *f.peer)[0] == 0, "armed for the mission", 30)
        t0 = obs.clock()
        ok(capsys, "mission", "start", *f.peer)
        f.text("Reached mission item 4", t0, timeout=120)
        f.until(lambda: not f.armed(), "the mission landed and disarmed", 60)
        assert "Received" in mp.text() and "parameters" in mp.text(), mp.text()[-2000:]   # MAVProxy was there
        # the CLI over TCP, through MAVProxy's relay
        assert "MIS_TAKEOFF_ALT" in ok(capsys, "param", "get", "MIS_TAKEOFF_ALT", "--url",
                                       f"tcp:127.0.0.1:{tcp_port}", "--timeout", "10")
    finally:
        if client_b is not None:
            client_b.close()
        mp.stop()
        v.stop()       # the counters are written at the stop; the logger hears the vehicle to its end
        if logger.poll() is None:
            logger.send_signal(signal.SIGINT)
        try:
            logger_out = logger.communicate(timeout=15)[0]
        except subprocess.TimeoutExpired:
            os.killpg(logger.pid, signal.SIGKILL)
            logger_out = logger.communicate()[0]
    assert logger.returncode == 0 and "packets" in logger_out, logger_out
    counters = _counters(v.workdir / "autopilot.log")
    mine = [m for _, m in read_tlog(tlog) if (m.get_srcSystem(), m.get_srcComponent()) == (v.sysid, 1)]
    seqs = [m.get_seq() for m in mine]
    gaps = [(a, b) for a, b in zip(seqs, seqs[1:]) if (b - a) & 0xFF != 1]
    assert seqs and seqs[0] == 0 and not gaps, f"{len(seqs)} messages, first {seqs[:1]}, gaps {gaps[:10]}"
    chunks = [m for m in mine if m.get_type() == "STATUSTEXT"]
    reached = [m.seq for m in mine if m.get_type() == "MISSION_ITEM_REACHED"]
    assert len(chunks) == counters["sent_statustext"] > 0
    assert len(reached) == counters["sent_item_reached"] > 0
    assert reached == sorted(reached) and reached[-1] == 4, reached    # the mission's items, in order
    assembler = StatusTextAssembler()
    texts = [st.text for st in (assembler.add(m, (v.sysid, 1), 0.0) for m in chunks) if st is not None]
    for expected in ("FDD: rotor 2 lost", "Rebooted", "Landed", "Disarmed", "Mission finished"):
        assert any(t.startswith(expected) for t in texts), (expected, texts)
    seen = [s.text for s in obs.statustexts if (s.sysid, s.compid) == (v.sysid, 1)]
    assert set(seen) <= set(texts), set(seen) - set(texts)     # the observer saw nothing the logger missed
