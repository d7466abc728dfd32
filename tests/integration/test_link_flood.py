"""20,000 random and malformed datagrams to every port of both processes during a lockstep
scenario: all are counted and dropped, the flight goes to the end, and it is still the
in-process flight bit for bit."""
import json
import os
import random
import socket
import threading
import time

import numpy as np

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from groundstation.harness.scenario.inproc import run_inproc  # noqa: E402
from groundstation.harness.scenario.spec import parse_scenario  # noqa: E402
from groundstation.harness.scenario.udp import run_udp_full  # noqa: E402

N_PER_PORT = 20_000
SCENARIO = {"name": "flood", "duration": 6.0, "seed": 5, "initial": {"position": [0.0, 0.0, 2.5], "airborne": True},
            "mission_start": 0.2, "waypoints": [{"position": [1.0, 1.0, 2.5], "speed": 1.0}],
            "events": [{"t": 3.0, "kind": "fail", "rotor": 4}]}


def _valid_frames(rng):
    """Well-formed frames that must still be ignored: other systems, foreign actuators,
    sensor sets from a stranger, messages nobody handles."""
    stranger = mavlink2.MAVLink(None, srcSystem=77, srcComponent=1)
    cov = [float("nan")] + [0.0] * 20
    frames = [
        stranger.heartbeat_encode(2, 3, 0, 0, 4).pack(stranger),
        stranger.command_long_encode(9, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(stranger),     # for sysid 9
        stranger.hil_actuator_controls_encode(0, [1.0] * 16, 128, 1).pack(stranger),
        stranger.param_set_encode(9, 25, b"SIM_ROT1_EFF", 0.0, 9).pack(stranger),            # for sysid 9
        stranger.odometry_encode(0, 1, 1, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0, 0, 0, 0, cov, cov).pack(stranger)
        + b"".join(stranger.raw_rpm_encode(i, 0.0).pack(stranger) for i in range(4)),
        stranger.debug_encode(1, 2, 3.0).pack(stranger),
    ]
    return frames


def _datagram(rng, frames):
    kind = rng.randrange(9)
    f = frames[rng.randrange(len(frames))]
    if kind == 0:
        return bytes(rng.getrandbits(8) for _ in range(rng.randrange(1, 300)))
    if kind == 1:
        return f[: rng.randrange(1, len(f))]                                   # truncated
    if kind == 2:
        b = bytearray(f)
        b[-1] ^= 0xFF                                                          # wrong CRC
        return bytes(b)
    if kind == 3:
        b = bytearray(f)
        b[7:10] = bytes([0xFF, 0xFF, 0x0F])                                    # unknown message id
        return bytes(b)
    if kind == 4:
        return bytes([0xFE, rng.randrange(256)]) + bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 60)))
    if kind == 5:
        return bytes([0xFD]) * rng.randrange(1, 50)                            # only start bytes
    if kind == 6:
        return f + f[: rng.randrange(1, len(f))]                               # good + partial
    if kind == 7:
        return bytes(rng.getrandbits(8) for _ in range(rng.choice([1500, 5000, 9000])))   # oversize
    return f                                                                   # valid, not for us


def _flood(port, seed, counter):
    rng = random.Random(seed)
    frames = _valid_frames(rng)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent = 0
    try:
        while sent < N_PER_PORT:
            for _ in range(50):
                try:
                    s.sendto(_datagram(rng, frames), ("127.0.0.1", port))
                except OSError:
                    pass      # ICMP refusals from earlier sends, full buffers
                sent += 1
            time.sleep(0.002)
    finally:
        counter[port] = sent
        s.close()


def test_flood_on_every_port_changes_nothing(tmp_path):
    sc = parse_scenario(SCENARIO)
    threads, counts = [], {}

    def started(ports):
        for i, key in enumerate(("plant", "autopilot_sim", "autopilot_gcs")):
            t = threading.Thread(target=_flood, args=(ports[key], i, counts), daemon=True)
            t.start()
            threads.append(t)

    udp = run_udp_full(sc, out_dir=tmp_path, inject="mavlink", on_started=started, timeout_s=90)
    for t in threads:
        t.join(timeout=60)
    assert len(counts) == 3 and all(v == N_PER_PORT for v in counts.values())
    ref = run_inproc(sc)
    np.testing.assert_array_equal(udp.log, ref.log)
    assert udp.report["fdd_motor"] == ref.report["fdd_motor"]

    def stats(name, key):
        for line in reversed((tmp_path / name).read_text().splitlines()):
            if line.startswith("{"):
                return json.loads(line)[key]
        raise AssertionError(f"no counters in {name}")

    p, a = stats("plant.err", "plant_stats"), stats("autopilot.err", "autopilot_stats")
    assert p["ticks"] >= 3000 and a["sensor_steps"] >= 3000
    dropped_p = p["bad_datagrams"] + p["truncated"] + p["bad_frames"] + p["foreign_actuators"] + p["not_for_us"]
    dropped_a = a["bad_datagrams"] + a["truncated"] + a["bad_frames"] + a["foreign"] + a["not_for_us"]
    assert dropped_p > 1000 and dropped_a > 1000
    assert p["foreign_actuators"] > 0 and a["foreign"] > 0 and a["not_for_us"] > 0
