"""The telemetry stream scheduler (autopilot/node/streams.py): what is due on the simulation
clock, phases, no bursts, and the SET/GET_MESSAGE_INTERVAL semantics."""
import os

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.gcs import telemetry as tm  # noqa: E402
from autopilot.node.streams import TICK_US, StreamScheduler, default_interval_us  # noqa: E402

R = mavlink2
RATES = {101: 50.0, 102: 10.0, 103: 4.0, 104: 0.0, 105: 10.0}   # Hz of simulation time


def run(sched, t0_us, t1_us):
    """{id: [times due]} over the ticks in [t0, t1)."""
    sent = {}
    for t in range(t0_us, t1_us, TICK_US):
        if t >= sched.next_due:
            for mid in sched.due(t):
                sent.setdefault(mid, []).append(t)
        else:
            assert sched.due(t) == []          # next_due is a true lower bound
    return sent


def test_each_stream_runs_at_its_rate_of_simulation_time():
    sched = StreamScheduler(RATES)
    sent = run(sched, 0, 10_000_000)           # 10 s of simulation
    assert 104 not in sent                     # rate 0: off
    for mid, hz in RATES.items():
        if hz:
            assert len(sent[mid]) == round(10 * hz)
            gaps = {b - a for a, b in zip(sent[mid], sent[mid][1:])}
            assert gaps == {default_interval_us(hz)}


def test_phases_are_staggered_and_paired_streams_share_phase_zero():
    sched = StreamScheduler(RATES, paired=(102, 105))
    first = {mid: times[0] for mid, times in run(sched, 0, 2_000_000).items()}
    assert first[102] == first[105] == 0
    assert first[101] == (1 * 3 * TICK_US) % 20_000
    assert first[103] == (3 * 3 * TICK_US) % 250_000
    unpaired = run(StreamScheduler(RATES), 0, 2_000_000)
    assert unpaired[102][0] != unpaired[105][0]


def test_the_default_rates_of_the_node_stream_every_message():
    sched = StreamScheduler(tm.DEFAULT_RATES_HZ)
    sent = run(sched, 0, 2_000_000)
    for mid, hz in tm.DEFAULT_RATES_HZ.items():
        assert (mid in sent) == (hz > 0)
        if hz > 0:
            assert abs(len(sent[mid]) - 2 * hz) <= 1


def test_far_behind_means_one_message_not_a_burst():
    sched = StreamScheduler({101: 50.0})
    sched.due(0)
    assert sched.due(1_000_000) == [101]       # one second late: once
    assert sched.due(1_000_000 + TICK_US) == []
    assert sched.due(1_020_000) == [101]       # and on from the late time


def test_restart_makes_every_stream_due_at_the_restart_time():
    sched = StreamScheduler(RATES)
    run(sched, 0, 5_000_000)
    sched.restart(0)
    assert sched.next_due == 0
    assert sorted(sched.due(0)) == [101, 102, 103, 105]


def test_set_interval_semantics():
    sched = StreamScheduler(RATES, fixed={0: 1_000_000})
    ok, denied, unsupported = R.MAV_RESULT_ACCEPTED, R.MAV_RESULT_DENIED, R.MAV_RESULT_UNSUPPORTED
    assert sched.set_interval(0, 500_000, 0) == denied            # fixed (HEARTBEAT)
    assert sched.interval_us(0) == 1_000_000
    assert sched.set_interval(999, 100_000, 0) == unsupported     # not streamed
    assert sched.interval_us(999) == 0
    assert sched.set_interval(101, -5, 0) == denied
    run(sched, 0, 40_000)
    assert sched.set_interval(101, 100_000, 40_000) == ok
    assert sched.interval_us(101) == 100_000
    sent = run(sched, 40_000, 400_000)[101]
    assert sent == [40_000, 140_000, 240_000, 340_000]           # due at once, then every 100 ms
    assert sched.set_interval(101, 500, 0) == ok                  # at most one per control tick
    assert sched.interval_us(101) == TICK_US
    assert sched.set_interval(101, -1, 0) == ok                   # off
    assert sched.interval_us(101) == -1
    assert 101 not in run(sched, 400_000, 600_000)
    assert sched.set_interval(101, 0, 0) == ok                    # back to the default
    assert sched.interval_us(101) == default_interval_us(RATES[101])


def test_with_every_stream_off_nothing_is_ever_due():
    sched = StreamScheduler(RATES)
    for mid in RATES:
        sched.set_interval(mid, -1, 0)
    assert sched.next_due == float("inf")
    assert run(sched, 0, 1_000_000) == {}
