"""groundstation.harness.scenario.live: the in-process runner publishes the same topics
(``scenario run --zenoh``) through a router on a loopback port picked free at run time, and
flies the same flight to the bit as without."""
import socket
import threading
from pathlib import Path

import numpy as np

from autopilot.node.topics import SCHEMAS as AP
from ftsitl.topics.bus import ZenohSpec, open_session
from ftsitl.topics.schema import Decoder
from groundstation.cli import main
from groundstation.harness.scenario.inproc import run_inproc
from groundstation.harness.scenario.spec import parse_scenario
from sitl_plant.node.topics import SCHEMAS as PLANT


def test_inproc_publishes_the_topics_and_flies_the_same(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        ep = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    router = open_session(ZenohSpec("router", listen=(ep,)))
    got, lock = {}, threading.Lock()

    def on(smp):
        with lock:
            got.setdefault(str(smp.key_expr), []).append(smp.payload.to_bytes())
    schemas = {}
    sub = router.declare_subscriber("ftsitl/5/*/*", on)

    sc = parse_scenario({"name": "live", "duration": 3.0, "seed": 2,
                         "initial": {"position": [0.0, 0.0, 2.0], "airborne": True},
                         "events": [{"t": 1.0, "kind": "fail", "rotor": 2}]})
    try:
        quiet = run_inproc(sc)
        live = run_inproc(sc, zenoh=ZenohSpec("peer", connect=(ep,)), sysid=5)
        np.testing.assert_array_equal(live.log, quiet.log)
        for rep in router.get("ftsitl/5/*/*/schema", timeout=1.0):   # the session is closed: none left
            schemas[str(rep.ok.key_expr)] = rep.ok.payload.to_bytes()
    finally:
        sub.undeclare()
        router.close()
    assert schemas == {}
    with lock:
        keys = set(got)
    assert {"ftsitl/5/autopilot/failure_detector_status", "ftsitl/5/plant/ground_truth",
            "ftsitl/5/plant/plant_status"} <= keys
    fdd = [row for r in got["ftsitl/5/autopilot/failure_detector_status"]   # each payload: 1 or more samples
           for row in Decoder(AP["failure_detector_status"].to_json(5)).decode_all(r)]
    truth = [row for r in got["ftsitl/5/plant/ground_truth"]
             for row in Decoder(PLANT["ground_truth"].to_json(5)).decode_all(r)]
    for rows in (fdd, truth):
        ts = [r["timestamp_us"] for r in rows]
        assert ts == sorted(ts) and len(set(ts)) == len(ts) and len(ts) >= 100   # 50 Hz over 3 s
    assert fdd[-1]["lost"] == 2.0 and fdd[0]["lost"] == 0.0   # the FDD's decision came through
    assert abs(truth[0]["z"] - 2.0) < 0.1


def test_cli_zenoh_options_are_checked(capsys):
    hover = str(Path(__file__).resolve().parents[2] / "scenarios" / "hover.toml")
    assert main(["scenario", "run", hover, "--zenoh", "--transport", "udp"]) == 2
    assert "--zenoh needs the in-process transport" in capsys.readouterr().err
    assert main(["scenario", "run", hover, "--zenoh-connect", "tcp/127.0.0.1:1"]) == 2
    assert "need --zenoh" in capsys.readouterr().err
