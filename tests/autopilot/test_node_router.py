"""Routing decisions of the autopilot node (autopilot/node/router.py), without sockets."""
import os

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.node import router as rt  # noqa: E402

R = mavlink2
NAN = float("nan")


def msg(m, src=(255, 190)):
    m._header = R.MAVLink_header(m.id, srcSystem=src[0], srcComponent=src[1])
    return m


def command(target, src=(255, 190)):
    return msg(R.MAVLink_command_long_message(target[0], target[1], 400, 0, 1, *[NAN] * 6), src)


def heartbeat(src=(255, 190)):
    return msg(R.MAVLink_heartbeat_message(R.MAV_TYPE_GCS, R.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3), src)


def test_ground_station_messages_go_to_the_plant_here_or_nowhere():
    r = rt.Router(sysid=3, compid=1, plant_compid=25)
    assert r.from_gcs(command((3, 25)), "link", ("127.0.0.1", 1)) == rt.TO_PLANT
    assert r.from_gcs(command((3, 1)), "link", ("127.0.0.1", 1)) == rt.FOR_US
    assert r.from_gcs(command((3, 0)), "link", ("127.0.0.1", 1)) == rt.FOR_US     # broadcast: not forwarded
    assert r.from_gcs(command((0, 0)), "link", ("127.0.0.1", 1)) == rt.FOR_US
    assert r.from_gcs(heartbeat(), "link", ("127.0.0.1", 1)) == rt.FOR_US         # untargeted
    assert r.from_gcs(command((4, 1)), "link", ("127.0.0.1", 1)) == rt.NOT_FOR_US  # another vehicle
    assert r.from_gcs(command((3, 50)), "link", ("127.0.0.1", 1)) == rt.NOT_FOR_US  # another component
    assert r.from_gcs(command((0, 25)), "link", ("127.0.0.1", 1)) == rt.NOT_FOR_US


def test_routes_follow_the_last_place_a_sender_was_heard():
    r = rt.Router(1, 1, 25)
    assert r.route((255, 190)) is None
    r.from_gcs(heartbeat((255, 190)), "A", ("127.0.0.1", 10))
    assert r.route((255, 190)) == ("A", ("127.0.0.1", 10))
    r.from_gcs(command((1, 1), src=(255, 190)), "B", ("127.0.0.1", 11))
    assert r.route((255, 190)) == ("B", ("127.0.0.1", 11))


def test_the_oldest_route_is_forgotten_beyond_the_limit():
    r = rt.Router(1, 1, 25, max_routes=4)
    for k in range(6):
        r.from_gcs(heartbeat((200 + k, 1)), "A", ("127.0.0.1", k))
    assert r.route((200, 1)) is None and r.route((201, 1)) is None
    assert [r.route((200 + k, 1))[1][1] for k in range(2, 6)] == [2, 3, 4, 5]


def test_plant_messages_answer_us_or_are_forwarded_to_their_target():
    r = rt.Router(1, 1, 25)
    r.from_gcs(heartbeat((255, 190)), "A", ("127.0.0.1", 10))
    plant = (1, 25)
    ack_for_us = msg(R.MAVLink_command_ack_message(420, 0, 0, 0, 1, 1), plant)
    assert r.from_plant(ack_for_us) == (rt.PLANT_ACK, None)
    for_us = msg(R.MAVLink_command_long_message(1, 1, 400, 0, *[0.0] * 7), plant)
    assert r.from_plant(for_us) == (rt.FOR_US, None)
    ack_for_gcs = msg(R.MAVLink_command_ack_message(420, 0, 0, 0, 255, 190), plant)
    assert r.from_plant(ack_for_gcs) == (rt.FORWARD, ("A", ("127.0.0.1", 10)))
    ack_for_stranger = msg(R.MAVLink_command_ack_message(420, 0, 0, 0, 250, 1), plant)
    assert r.from_plant(ack_for_stranger) == (rt.FORWARD, None)           # every link
    crash = msg(R.MAVLink_named_value_int_message(0, b"SIM_CRASH", 1), plant)
    assert r.from_plant(crash) == (rt.FORWARD, None)                      # untargeted
    to_all = msg(R.MAVLink_command_ack_message(420, 0, 0, 0, 0, 0), plant)
    assert r.from_plant(to_all) == (rt.FORWARD, None)


def test_what_may_reach_the_plant():
    def param_set(name):
        return msg(R.MAVLink_param_set_message(1, 25, name.encode(), 0.0, R.MAV_PARAM_TYPE_REAL32))
    inject = msg(R.MAVLink_command_long_message(1, 25, 420, 0, 101, 1, 2, 0, 0, 0, 0))
    setup = msg(R.MAVLink_setup_signing_message(1, 25, [1] * 32, 5))
    for m in (inject, param_set("SIM_ROT1_EFF"), param_set("SIM_ENGINE_FAIL"), param_set("SIM_ENGINE_MUL")):
        assert "SYS_FAILURE_EN = 0" in rt.plant_refusal(m, failure_enabled=False)
        assert rt.plant_refusal(m, failure_enabled=True) is None
    for name in ("SIM_HOLD_TICK", "SIM_WIND_FX", "SIM_SPEEDUP"):   # the simulation's own settings
        assert rt.plant_refusal(param_set(name), failure_enabled=False) is None
    assert rt.plant_refusal(msg(R.MAVLink_param_request_list_message(1, 25)), failure_enabled=False) is None
    for enabled in (False, True):
        assert "never forwarded" in rt.plant_refusal(setup, failure_enabled=enabled)


def test_the_simulators_reboot_goes_through_but_not_in_flight():
    reboot = msg(R.MAVLink_command_long_message(1, 25, R.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0, 1, 0, 0, 0, 0, 0, 0))
    assert rt.plant_refusal(reboot, failure_enabled=False) is None          # not a failure injection
    assert "disarm first" in rt.plant_refusal(reboot, failure_enabled=True, flying=True)
