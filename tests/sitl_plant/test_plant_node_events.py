"""World events of the plant node (sitl_plant/node/events.py): timed events at their ticks and
the MAV_CMD_INJECT_FAILURE decisions, without sockets."""
import math
import os

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from sitl_plant.airframe import default_airframe  # noqa: E402
from sitl_plant.events import Event, parse_events  # noqa: E402
from sitl_plant.node.events import FAILURE_TYPE_WRONG, EventSchedule, Injection, injection  # noqa: E402
from sitl_plant.world import World  # noqa: E402

R = mavlink2
NAN = float("nan")
INJECT, MOTOR = R.MAV_CMD_INJECT_FAILURE, R.FAILURE_UNIT_SYSTEM_MOTOR
OK, OFF = R.FAILURE_TYPE_OK, R.FAILURE_TYPE_OFF


def test_events_come_due_at_their_tick_once_in_time_order():
    events = parse_events([{"t": 0.0101, "kind": "restore", "rotor": 2},
                           {"t": 0.01, "kind": "fail", "rotor": 2},
                           {"t": 0.0, "kind": "wind", "form": "off"}])
    sched = EventSchedule(events)
    assert sched.next_tick == 0
    assert [e.kind for e in sched.due(0)] == ["wind"]
    assert sched.next_tick == 5 and sched.due(4) == []
    assert [e.kind for e in sched.due(5)] == ["fail"]        # t = 0.01 s is tick 5
    assert sched.next_tick == 6
    assert [e.kind for e in sched.due(6)] == ["restore"]     # 0.0101 s: the first tick at or after it
    assert sched.next_tick == math.inf
    assert sched.due(6) == [] and sched.due(10_000) == []
    assert EventSchedule().next_tick == math.inf


def test_a_late_tick_takes_every_event_due_by_then():
    sched = EventSchedule([Event(0.02, "fail", rotor=1), Event(0.01, "fail", rotor=3)])
    assert [e.rotor for e in sched.due(100)] == [3, 1]


def test_apply_due_changes_the_world_and_reports_refusals():
    world = World(default_airframe(), seed=0)
    sched = EventSchedule([Event(0.0, "fail", rotor=2, effectiveness=0.3), Event(0.0, "fail", rotor=7)])
    lines = sched.apply_due(world, 0)
    assert world.rotor_effectiveness[1] == 0.3
    assert lines[0] == "event at t = 0.000 s: fail: rotor 2 effectiveness 0.3"
    assert lines[1].startswith("event at t = 0.000 s: fail: refused: rotor must be 1..4")


@pytest.mark.parametrize("args, expected", [
    ((INJECT, MOTOR, OFF, 2, NAN, False), Injection(R.MAV_RESULT_ACCEPTED, (2,), 0.0)),
    ((INJECT, MOTOR, OFF, 0, NAN, True), Injection(R.MAV_RESULT_ACCEPTED, (1, 2, 3, 4), 0.0)),
    ((INJECT, MOTOR, OK, 4, NAN, False), Injection(R.MAV_RESULT_ACCEPTED, (4,), 1.0)),
    ((INJECT, MOTOR, FAILURE_TYPE_WRONG, 1, 0.4, False), Injection(R.MAV_RESULT_ACCEPTED, (1,), 0.4)),
    ((INJECT, MOTOR, FAILURE_TYPE_WRONG, 1, 1.5, False), Injection(R.MAV_RESULT_DENIED)),
    ((INJECT, MOTOR, FAILURE_TYPE_WRONG, 1, NAN, False), Injection(R.MAV_RESULT_DENIED)),
    ((INJECT, MOTOR, OFF, 5, NAN, False), Injection(R.MAV_RESULT_DENIED)),
    ((INJECT, MOTOR, OFF, 1.5, NAN, False), Injection(R.MAV_RESULT_DENIED)),
    ((INJECT, MOTOR, OFF, NAN, NAN, False), Injection(R.MAV_RESULT_DENIED)),
    ((INJECT, 100, OFF, 1, NAN, False), Injection(R.MAV_RESULT_UNSUPPORTED)),
    ((INJECT, NAN, OFF, 1, NAN, False), Injection(R.MAV_RESULT_UNSUPPORTED)),
    ((INJECT, MOTOR, 2, 1, NAN, False), Injection(R.MAV_RESULT_UNSUPPORTED)),
    ((400, 1, NAN, NAN, NAN, False), Injection(R.MAV_RESULT_UNSUPPORTED)),
    ((400, 1, NAN, NAN, NAN, True), Injection(None)),               # a broadcast not for us: silence
])
def test_injection_decisions(args, expected):
    got = injection(*args)
    assert got.result == expected.result and got.rotors == expected.rotors
    if got.result == R.MAV_RESULT_ACCEPTED:
        assert math.isclose(got.effectiveness, expected.effectiveness)


def test_a_resumed_plant_skips_the_events_it_already_had():
    sched = EventSchedule([Event(t=1.0, kind="fail", rotor=1), Event(t=3.0, kind="fail", rotor=2)])
    sched.skip_to(1000)                                  # resumed at t = 2 s
    assert sched.next_tick == 1500 and [e.rotor for e in sched.due(1500)] == [2]
