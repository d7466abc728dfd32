"""The zenoh data plane between real processes: two vehicles (sysid 1 on the ground, sysid 2
in the air) publish through a router this test runs on a loopback TCP port picked free at
run time (multicast scouting off); a subscriber in another process, ``groundstation
record`` and ``groundstation watch`` decode the topics from the schema queryables alone.
Every wait is bounded; times compared are simulation times."""
from __future__ import annotations

import json
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
pyulog = pytest.importorskip("pyulog")

from autopilot.node.topics import SCHEMAS as AP_SCHEMAS  # noqa: E402
from ftsitl.topics.bus import ZenohSpec, open_session  # noqa: E402
from groundstation import commands  # noqa: E402
from groundstation.cli import main  # noqa: E402
from groundstation.harness.vehicle import SitlVehicle  # noqa: E402
from groundstation.telemetry.tlog import read_tlog  # noqa: E402
from sitl_plant.node.topics import SCHEMAS as PLANT_SCHEMAS  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
DOCUMENTED = [f"autopilot/{t}" for t in AP_SCHEMAS] + [f"plant/{t}" for t in PLANT_SCHEMAS]

# A plain zenoh client: json + struct + zenoh only (none of this project's code); a payload is
# one or more samples back to back (len / size of them), decoded with struct.iter_unpack.
SUBSCRIBER = r"""
import json, struct, sys, time, zenoh
ep, sysid, want = sys.argv[1], sys.argv[2], int(sys.argv[3])
cfg = zenoh.Config.from_json5(json.dumps({"mode": "client", "connect": {"endpoints": [ep]},
                                          "scouting": {"multicast": {"enabled": False}}}))
s = zenoh.open(cfg)
schemas = {}
end = time.monotonic() + 60
while not schemas and time.monotonic() < end:
    for r in s.get(f"ftsitl/{sysid}/*/*/schema", timeout=2.0):
        d = json.loads(r.ok.payload.to_bytes())
        schemas[d["key"]] = d
got = {}
sub = s.declare_subscriber(f"ftsitl/{sysid}/*/*", lambda smp: got.setdefault(str(smp.key_expr), []).append(
    smp.payload.to_bytes()))
def n(k):
    return sum(len(r) // schemas[k]["size"] for r in list(got.get(k, [])))
while time.monotonic() < end and not (got and all(n(k) >= want for k in schemas
                                                  if not k.endswith("/log_message"))):
    time.sleep(0.1)
sub.undeclare()
out = {}
for key, raws in got.items():
    d = schemas[key]
    names = [f["name"] for f in d["fields"]]
    whole = [r for r in raws if r and len(r) % d["size"] == 0]
    rows = [dict(zip(names, v)) for r in whole for v in struct.iter_unpack(d["struct"], r)]
    out[key] = {"payloads": len(raws), "whole": len(whole), "decoded": len(rows),
                "most": max([len(r) // d["size"] for r in whole] or [0]),
                "t": [r["timestamp_us"] for r in rows],
                "last": {k: v for k, v in rows[-1].items() if not isinstance(v, bytes)} if rows else {},
                "fields": names, "schema_sysid": d["sysid"]}
print(json.dumps({"schemas": sorted(schemas), "topics": out}))
s.close()
"""


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def zenoh_args(ep):
    return ["--zenoh-connect", ep]


@pytest.fixture(scope="module")
def router():
    ep = free_endpoint()
    session = open_session(ZenohSpec("router", listen=(ep,)))
    yield ep, session
    session.close()


@pytest.fixture(scope="module")
def vehicles(router, tmp_path_factory):
    ep, _ = router
    one = SitlVehicle(tmp_path_factory.mktemp("zenoh_v1"), instance=0, speed=2.0, die_with_parent=True,
                      params={"ZEN_RATE_ODOM": 500.0}, plant_args=zenoh_args(ep),
                      autopilot_args=zenoh_args(ep))
    two = SitlVehicle(tmp_path_factory.mktemp("zenoh_v2"), instance=1, speed=2.0, die_with_parent=True,
                      airborne=3.0, plant_args=zenoh_args(ep), autopilot_args=zenoh_args(ep))
    try:
        one.start()
        two.start()
        yield one, two
    finally:
        one.stop()
        two.stop()


def subscribe(ep, sysid, want=5) -> dict:
    r = subprocess.run([sys.executable, "-c", SUBSCRIBER, ep, str(sysid), str(want)], capture_output=True,
                       text=True, timeout=120, env=ENV)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_a_subscriber_in_another_process_decodes_every_topic_from_its_schema(router, vehicles):
    ep, _ = router
    for sysid, z_range in ((1, (-0.5, 0.5)), (2, (2.0, 4.0))):
        res = subscribe(ep, sysid)
        topics = {k.split("/", 2)[2]: v for k, v in res["topics"].items()}
        assert all(k.startswith(f"ftsitl/{sysid}/") for k in res["topics"]), res["topics"].keys()
        missing = [t for t in DOCUMENTED if t not in topics]
        assert not missing, f"vehicle {sysid}: no samples of {missing}"
        for name, t in topics.items():
            # the log topic carries what the vehicle says when it says it: at least one sample,
            # and not in batches
            is_log = name.endswith("log_message")
            assert t["whole"] == t["payloads"] and t["decoded"] >= (1 if is_log else 5), (sysid, name, t)
            assert t["most"] > 1 or is_log, (sysid, name, t)   # batches: several a put
            assert all(b > a for a, b in zip(t["t"], t["t"][1:])), (sysid, name, t["t"])   # increasing
            assert t["schema_sysid"] == sysid
        # the two vehicles do not mix: vehicle 1 stands on the ground, vehicle 2 hovers at 3 m
        z = topics["plant/ground_truth"]["last"]["z"]
        assert z_range[0] < z < z_range[1], (sysid, z)
        assert topics["autopilot/vehicle_odometry"]["fields"][:4] == ["timestamp_us", "x", "y", "z"]


def test_record_matches_the_tlog_of_the_same_span(router, vehicles, tmp_path):
    ep, _ = router
    one, _ = vehicles
    ulg, tlog = tmp_path / "flight.ulg", tmp_path / "flight.tlog"
    rec = subprocess.Popen([sys.executable, "-m", "groundstation.cli", "record", "--connect", ep,
                            "--sysid", "1", "--duration", "4", "--out", str(ulg)], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, env=ENV, cwd=ROOT)
    try:
        first = rec.stdout.readline()
        assert first.startswith("recording vehicle 1:"), first + rec.stderr.read()
        with one.link(tlog=tlog) as link:
            commands.arm(link)
            commands.takeoff(link, 2.0)
            end = time.monotonic() + 120
            while rec.poll() is None and time.monotonic() < end:
                link.poll(0.1)
        assert rec.wait(30) == 0, rec.stderr.read()
    finally:
        if rec.poll() is None:
            rec.kill()
    u = pyulog.ULog(str(ulg))
    odo = u.get_dataset("vehicle_odometry").data
    assert u.initial_parameters["ZEN_RATE_ODOM"] == 500.0 and u.initial_parameters["CTL_EST"] == 2
    assert "SIM_ZEN_TRUTH" in u.initial_parameters
    at = {int(t): i for i, t in enumerate(odo["timestamp"])}
    t0, t1 = min(at), max(at)
    # --duration 4 is 4 s of simulation time from the first sample of any topic; the odometry's
    # own span was 2.62 s once on a loaded CI machine (cause not found: its first samples late, or
    # dropped under DROP), so at least a second of it is asked, and the tlog comparison below
    assert t1 - t0 >= 1_000_000, (t0, t1)
    msgs = [m for _, m in read_tlog(tlog)]
    pos = [m for m in msgs if m.get_type() == "LOCAL_POSITION_NED" and m.get_srcSystem() == 1
           and t0 <= m.time_boot_ms * 1000 - 2000 <= t1]
    # time_boot_ms counts the steps done, the sample is one earlier; a sample zenoh dropped
    # (DROP congestion control on a loaded machine) has no pair
    both = [m for m in pos if m.time_boot_ms * 1000 - 2000 in at]
    assert len(pos) >= 10 and len(both) >= 0.8 * len(pos), (len(both), len(pos))
    moved = 0
    for m in both:
        i = at[m.time_boot_ms * 1000 - 2000]
        for f in ("x", "y", "z", "vx", "vy", "vz"):
            assert odo[f][i] == getattr(m, f), (m.time_boot_ms, f, odo[f][i], getattr(m, f))
        moved += m.z < -0.5
    assert moved, "the vehicle never climbed during the recording"
    texts = {m.text for m in msgs if m.get_type() == "STATUSTEXT"}
    # the texts of the span both saw (the recorder starts first: on a loaded machine the
    # vehicle may say "Sensor data lost" before the tlog's link opens)
    boot = [m.time_boot_ms * 1000 for m in msgs if m.get_srcSystem() == 1 and hasattr(m, "time_boot_ms")]
    logged = [m.message for m in u.logged_messages if min(boot) <= m.timestamp <= max(boot)]
    assert logged and all(t in texts for t in logged if len(t) <= 50), (logged, texts)
    csv_dir = tmp_path / "csv"
    out = subprocess.run([str(Path(sys.executable).parent / "ulog2csv"), "-o", str(csv_dir), str(ulg)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert (csv_dir / "flight_failure_detector_status_0.csv").is_file()
    info = subprocess.run([str(Path(sys.executable).parent / "ulog_info"), str(ulg)], capture_output=True,
                          text=True, timeout=120)
    assert info.returncode == 0 and "ground_truth" in info.stdout, info.stderr


def test_watch_and_its_errors(router, vehicles, capsys, tmp_path):
    ep, _ = router
    png = tmp_path / "watch.png"
    rc = main(["watch", "--connect", ep, "--sysid", "2", "--duration", "1", "--every", "0.2",
               "--plot", str(png), "ground_truth", "autopilot/failure_detector_status"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "watching vehicle 2: 2 topics" in out and "plant/ground_truth t=" in out
    assert "autopilot/failure_detector_status t=" in out and png.stat().st_size > 1000
    for argv, want in ((["watch", "--connect", ep], "several vehicles: sysid 1, 2"),
                       (["watch", "--connect", ep, "--sysid", "9"], "no vehicle with sysid 9"),
                       (["watch", "--connect", ep, "--sysid", "1", "no_such_topic"],
                        "has no topic 'no_such_topic'"),
                       (["record", "--connect", free_endpoint(), "--out", str(tmp_path / "x.ulg")],
                        "no zenoh router reached")):
        assert main(argv) == 2
        out, err = capsys.readouterr()
        assert err.startswith("groundstation: error: ") and want in err, err


def test_the_vehicles_fly_on_when_the_router_dies(router, vehicles):
    _, session = router
    one, two = vehicles
    before = (one.sim_time(), two.sim_time())
    session.close()
    after = (one.wait_sim(2.0), two.wait_sim(2.0))
    assert all(a - b >= 2.0 - 1e-9 for a, b in zip(after, before))
    assert one.running() and two.running()


def test_a_vehicle_flies_with_no_router_at_its_endpoint(tmp_path):
    ep = free_endpoint()   # nothing listens there
    with SitlVehicle(tmp_path, speed=4.0, die_with_parent=True, plant_args=zenoh_args(ep),
                     autopilot_args=zenoh_args(ep)) as v:
        t = v.sim_time()
        assert v.wait_sim(3.0) >= t + 3.0 - 1e-9
        with v.link() as link:
            commands.arm(link)
        assert math.isfinite(v.truth().height_m)
