"""The denial-of-service bounds, short (bench/dos.py runs 20 s windows): against a hovering
vehicle paced at real time, 10 strangers heartbeating at 20 Hz each, or one peer sending
PARAM_SET at 100 Hz (every one a new value), leave a udpout ground station at least 90 % of
its telemetry and the simulation at least 0.95 x its rate; the flood is bounded where it
lands (the peer table refuses the strangers beyond it, the sender's budget drops most
PARAM_SETs, and what passes is committed at most every 0.1 s). The test checks the peer's share
of the vehicle's telemetry per simulated second; the wall-clock bounds (telemetry per wall
second, the simulation's real-time rate) depend on the machine's load and are measured by
``python bench/dos.py``, not asserted here."""
import pytest

from groundstation.harness.stress.dos import measure


@pytest.mark.parametrize("flood, sockets, hz", [("heartbeats", 10, 20.0), ("param_set", 1, 100.0)])
def test_a_flood_does_not_cut_another_peer_or_the_simulation(tmp_path, flood, sockets, hz):
    r = measure(flood, sockets=sockets, hz=hz, window=6.0, speed=1.0, tmp=tmp_path)
    assert r.flood_datagrams > 0.8 * sockets * hz * 6.0           # the flood was sent
    assert r.baseline.telemetry_per_s > 0 and r.baseline.sim_rate > 0
    assert r.telemetry_per_sim_s_ratio >= 0.9, r                 # its share of what the vehicle sends
    if flood == "heartbeats":
        assert r.autopilot["peers_refused"] > 0                    # strangers beyond the table
    else:
        assert r.autopilot["rate_limited"] > 0                     # the sender's budget
        assert 0 < r.autopilot["param_commits"] <= 10.0 * (6.0 + 4.0)     # at most every 0.1 s
