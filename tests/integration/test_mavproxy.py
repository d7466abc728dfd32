"""Stock MAVProxy, scripted through stdin, flies the vehicle unchanged: arm throttle, takeoff,
``wp load`` of a QGC WPL 110 file, ``long DO_SET_MODE 1 4 4`` (MAVProxy's ``mode NAME``
fails on PX4-type vehicles, a MAVProxy bug), ``param set``. Signed too: the vehicle gets its
key from ``groundstation signing setup PASSPHRASE`` (the ground station's code path), MAVProxy
signs with ``signing key PASSPHRASE`` (its own sha256 of the passphrase) and flies it, and
the same session from an unsigned MAVProxy changes nothing.

The real plant and autopilot (the plugin's ``sitl_vehicle``) run on free loopback ports at 2x
real time; the autopilot streams to two ground-station ports: MAVProxy's (``--master
sitl_vehicle.mavlink_url``, no ``ftp`` module) and the vehicle's own link (``sitl_vehicle.gcs``,
a ``groundstation.link.Link``), the observer that checks what the vehicle did. Every wait is
bounded; MAVProxy is stopped at the end.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from mavproxy_session import MAVPROXY_FOUND, MavProxy, wpl_file  # noqa: E402

from groundstation import signing  # noqa: E402
from groundstation.link import Link, heartbeat_mode, is_armed  # noqa: E402

if not MAVPROXY_FOUND:
    pytest.skip("MAVProxy (mavproxy.py) is not installed", allow_module_level=True)

STARTUP_S = 50.0
PASSPHRASE = "correct-horse-battery-staple"   # MAVProxy splits its commands on spaces


def until(link: Link, pred, timeout: float, what: str, mp: MavProxy):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        link.poll(0.05)
        if pred():
            return
    raise AssertionError(f"vehicle never {what}; MAVProxy said:\n{mp.text()[-3000:]}")


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
@pytest.mark.sitl(speed=2.0)
def test_mavproxy_session(sitl_vehicle, tmp_path: Path, signed: bool):
    mp = None
    obs = sitl_vehicle.gcs            # ready: heartbeat and pre-arm health heard
    try:
        if signed:
            assert signing.setup(obs, PASSPHRASE) == "Signing: key set"   # groundstation signing setup
            _unsigned_mavproxy_changes_nothing(sitl_vehicle.mavlink_url, obs, tmp_path)
        texts = lambda: [s.text for s in obs.statustexts]  # noqa: E731
        until(obs, lambda: any(t.startswith("Sensor data") for t in texts()) or obs.last.get("ATTITUDE"),
              20, "had sensor data", MavProxy.__new__(MavProxy))
        mp = MavProxy(sitl_vehicle.mavlink_url, tmp_path, [f"signing key {PASSPHRASE}"] if signed else ())
        # MAVProxy is connected once it has fetched the parameters
        end = time.monotonic() + 30
        while "Received" not in mp.text() and "parameters" not in mp.text() and time.monotonic() < end:
            obs.poll(0.1)
        hb = lambda: obs.heartbeat_of()  # noqa: E731

        mp.send("arm throttle")
        until(obs, lambda: hb() is not None and is_armed(hb()), 10, "armed", mp)
        mp.send("takeoff 2")
        until(obs, lambda: obs.last.get("LOCAL_POSITION_NED") is not None
              and -obs.last["LOCAL_POSITION_NED"].z > 1.7, 30, "reached 2 m", mp)

        wp = wpl_file(tmp_path / "square.waypoints")
        mp.send(f"wp load {wp}")
        until(obs, lambda: any(t == "Mission: 5 items" or False for t in texts())
              or "Sent all" in mp.text() or "Loaded 5" in mp.text() and "Sent" in mp.text(), 15,
              "received the mission", mp)
        items = obs.mission_download()
        assert [i.command for i in items] == [16, 22, 16, 16, 21], items

        mp.send("param set MIS_ACC_RAD 0.35")
        until(obs, lambda: abs(obs.param_get("MIS_ACC_RAD").value - 0.35) < 1e-6, 10, "took MIS_ACC_RAD", mp)

        t_mode = time.monotonic()
        mp.send("long DO_SET_MODE 1 4 4")
        until(obs, lambda: any(s.time >= t_mode and s.text == "Mode: AUTO.MISSION" for s in obs.statustexts)
              or (hb() is not None and heartbeat_mode(hb()) == "AUTO.MISSION"), 10, "started the mission", mp)
        until(obs, lambda: any(s.text == "Reached mission item 4" for s in obs.statustexts), 60,
              "finished the mission", mp)
        until(obs, lambda: hb() is not None and not is_armed(hb()), 40, "landed and disarmed", mp)
        assert "PreArm" not in mp.text() or "denied" not in mp.text().lower()
    finally:
        if mp is not None:
            mp.stop()
        sitl_vehicle.stop()              # its counters are written at the stop
    if signed:
        report = _report(sitl_vehicle.workdir / "autopilot.log")
        assert report["signing"] and report["auth_refused_types"].get("COMMAND_LONG:unsigned", 0) >= 1


def _unsigned_mavproxy_changes_nothing(url: str, obs: Link, tmp: Path):
    """A MAVProxy without the key: its arm and param set are refused, the vehicle stays put."""
    stranger = MavProxy(url, tmp)
    try:
        end = time.monotonic() + 30           # connected: it heard the vehicle's heartbeat
        while "Detected vehicle" not in stranger.text() and time.monotonic() < end:
            obs.poll(0.1)
        assert "Detected vehicle" in stranger.text(), stranger.text()[-3000:]
        stranger.send("param set MIS_ACC_RAD 0.45")
        stranger.send("arm throttle")
        end = time.monotonic() + 2            # two heartbeats at least after it sent them
        while time.monotonic() < end:
            obs.poll(0.1)
        hb = obs.heartbeat_of()
        assert hb is not None and not is_armed(hb)
        assert abs(obs.param_get("MIS_ACC_RAD").value - 0.3) < 1e-6     # the observer signs: answered
    finally:
        stranger.stop()


def _report(log: Path) -> dict:
    for line in reversed(log.read_text().splitlines()):
        if line.startswith('{"autopilot_stats"'):
            return json.loads(line)["autopilot_stats"]
    raise AssertionError(f"no counters in {log}")
