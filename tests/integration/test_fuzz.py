"""The fuzzer, short (bench/fuzz.py sends 100,000): hypothesis-driven datagrams over every
message both nodes handle, to all four ports of a vehicle flying its mission with a signing
key. Nothing dies, no NaN anywhere, parameters and mission unchanged, no lockstep stall over
0.5 s, and the vehicle flies its mission to the end."""
from groundstation.harness.stress.fuzz import run


def test_fuzzing_every_port_changes_nothing(tmp_path):
    # five loops of the mission: the storm has to end while the vehicle still flies, and a
    # loaded machine slows the hypothesis sender. Beside a 2-worker campaign the 4,000 datagrams
    # took 9.9 s of a 19.4 s run with three loops, 10.5 s of 26.8 s with five
    r = run(4000, seed=7, tmp=tmp_path, loops=5, rate=2000.0, timeout=300.0)
    assert r.datagrams == 4000 and all(n > 500 for n in r.per_port.values())
    assert r.deaths == 0 and r.handler_errors == {"autopilot": 0, "plant": 0}
    assert r.nan_found == {"telemetry": 0, "params": 0, "flight_log": 0, "state_log": 0}
    assert r.params_changed == [] and r.mission_unchanged
    assert r.stalls_over_0_5s == 0
    assert r.still_flying_after_fuzz and r.completed, r
    for reason in ("unsigned", "bad_signature", "replayed", "too_old"):
        assert r.refused[f"auth_{reason}"] > 0 and r.plant_refused[f"refused_{reason}"] > 0
    assert r.refused["auth_accepted"] > 500            # the authorised ones reached the handlers
