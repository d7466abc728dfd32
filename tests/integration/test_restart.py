"""The parameter file under kill -9 (issue 14, defect 5): an autopilot killed 20 times in the
middle of PARAM_SET bursts leaves a valid file holding every value it acknowledged, and no
temporary file (one kill in 20 used to leave one)."""
import json
import random
import signal
import sys
import time

from autopilot.params import SPEC_BY_NAME
from groundstation.harness.processes import free_udp_port, spawn, stop_processes
from groundstation.link import Link, mavlink2

NAMES = ("MPC_XY_VEL_MAX", "MIS_ACC_RAD", "LND_SPEED", "MPC_ACC_MAX")
KILLS = 20


def test_kill_9_during_param_set_bursts_loses_no_acknowledged_value(tmp_path):
    params = tmp_path / "params.json"
    rng = random.Random(14)
    acked: dict[str, float] = {}
    sent: dict[str, set] = {n: set() for n in NAMES}
    step = 0
    for kill in range(KILLS):
        link = Link("udpin:127.0.0.1:0", heartbeat_hz=0, target_system=1)
        cmd = [sys.executable, "-m", "autopilot.cli", "run", "--sim-port", str(free_udp_port()),
               "--plant-port", str(free_udp_port()), "--gcs-port", f"{link.local_address[1]}:0",
               "--params", str(params)]
        with open(tmp_path / "autopilot.err", "a") as err:
            proc = spawn(cmd, err)
        try:
            link.wait_heartbeat(60.0)
            end = time.monotonic() + rng.uniform(0.05, 0.4)
            pending = {}
            while time.monotonic() < end:            # a burst: no waiting for the answers
                name = NAMES[step % len(NAMES)]
                step += 1
                value = round(0.5 + 0.001 * step, 3)    # rising: a later value never goes back
                sent[name].add(value)
                pending[name] = value
                link.send(link.mav.param_set_encode(1, 1, name.encode(), value,
                                                    mavlink2.MAV_PARAM_TYPE_REAL32))
                for m in link.poll(0.002):
                    if m.get_type() == "PARAM_VALUE" and m.param_id in pending:
                        acked[m.param_id] = max(acked.get(m.param_id, 0.0), round(m.param_value, 3))
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=10)
            for m in link.poll(0.05):
                if m.get_type() == "PARAM_VALUE" and m.param_id in NAMES:
                    acked[m.param_id] = max(acked.get(m.param_id, 0.0), round(m.param_value, 3))
        finally:
            stop_processes([proc])
            link.close()
        left = sorted(p.name for p in tmp_path.iterdir())
        if not acked and left == ["autopilot.err"]:
            continue            # killed before it handled a PARAM_SET (a loaded machine): nothing to lose
        assert left == ["autopilot.err", "params.json"], (kill, left)
        saved = json.loads(params.read_text())              # valid JSON, every kill
        for name, value in acked.items():   # the file holds the values that are not the default
            got = round(saved.get(name, SPEC_BY_NAME[name].default), 3)
            assert got >= value and got in sent[name], (kill, name, value, got)
    assert len(acked) == len(NAMES)
