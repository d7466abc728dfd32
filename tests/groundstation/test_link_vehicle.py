"""The Link's vehicle protocols against a scripted vehicle on loopback: commands (tries,
the vehicle's reason, timeouts), parameters (bytewise ints, refusals, unknown names), and
a plant parameter at the plant's own address."""
from __future__ import annotations

import select

import pytest
from fake_vehicle import F32, FakeVehicle

from groundstation.link import (
    CommandDenied,
    CommandTimeout,
    CommandUnsupported,
    Link,
    ParamNotFound,
    ParamRejected,
    mavlink2,
)


def test_command_accepted_after_lost_tries(vehicle_link):
    link, veh = vehicle_link(answers={400: (0, None)}, drop=2)
    res = link.command_long(400, [1])
    assert res.ok and res.tries == 3 and len(veh.commands) == 3
    assert {c.confirmation for c in veh.commands} == {0}
    assert [c.param1 for c in veh.commands] == [1.0] * 3 and veh.commands[0].param7 == 0.0   # padded with 0
    assert link.target_system == 1 and res.target == (1, 1)


def test_command_denied_carries_the_statustext_reason(vehicle_link):
    denied = (mavlink2.MAV_RESULT_DENIED, "Command 400 denied: not on the ground")
    link, _ = vehicle_link(answers={400: denied})
    with pytest.raises(CommandDenied) as err:
        link.command_long(400, [1])
    assert err.value.reason == "not on the ground"
    assert str(err.value) == "COMPONENT_ARM_DISARM (400) denied by 1/1: not on the ground"


def test_the_reason_is_the_commands_refusal_text_not_a_later_warning(vehicle_link):
    # a fresh-clone CI run: "Sensor data back" came after the refusal's text and was shown as the reason
    texts = ["Command 400 denied: crashed", "Sensor data back"]
    link, _ = vehicle_link(answers={400: (mavlink2.MAV_RESULT_DENIED, texts),
                                    176: (mavlink2.MAV_RESULT_DENIED, ["Sensor data back"])})
    with pytest.raises(CommandDenied) as err:
        link.command_long(400, [1])
    assert err.value.reason == "crashed"
    with pytest.raises(CommandDenied) as err:     # no refusal text of its own: the last warning
        link.command_long(176, [1])
    assert err.value.reason == "Sensor data back"


def test_command_timeout_after_every_try_and_unsupported(vehicle_link):
    link, veh = vehicle_link(drop=100)
    with pytest.raises(CommandTimeout) as err:
        link.command_long(22, timeout=0.2, tries=4)
    res = err.value.cmd_result
    assert res.result is None and res.tries == 4 and res.timeout_s == 0.2 and len(veh.commands) == 4
    assert "after 4 tries (0.2 s each," in str(err.value)
    veh.drop = 0
    with pytest.raises(CommandUnsupported):
        link.command_long(31000)
    res = link.command_long(31000, check=False)
    assert res.result_name == "UNSUPPORTED" and not res.ok
    with pytest.raises(ValueError, match="7 params"):
        link.command_long(400, [0] * 8)


def test_command_int_carries_frame_and_position(vehicle_link):
    link, veh = vehicle_link(answers={192: (0, None)})
    link.command_int(192, [-1, 1, 0, 0], frame=mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                     x=473977420, y=85455940, z=2.5)
    m = veh.commands[-1]
    assert m.get_type() == "COMMAND_INT" and m.frame == mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert (m.x, m.y, m.z, m.param1, m.param2) == (473977420, 85455940, 2.5, -1.0, 1.0)


def test_params_bytewise_set_rejected_and_missing(vehicle_link):
    link, veh = vehicle_link()
    assert link.param_get("SYS_FAILURE_EN").value == 0
    pv = link.param_set("SYS_FAILURE_EN", 1)
    assert pv.value == 1 and veh.params["SYS_FAILURE_EN"][1] == 1
    assert link.cached_param("SYS_FAILURE_EN").value == 1
    assert link.param_set("MIS_TAKEOFF_ALT", 3.0).value == 3.0
    with pytest.raises(ParamRejected, match="kept 3 instead of 1000: MIS_TAKEOFF_ALT: 1000 out of range"):
        link.param_set("MIS_TAKEOFF_ALT", 1000)
    with pytest.raises(ParamNotFound, match="NO_SUCH.*after 2 tries"):
        link.param_get("NO_SUCH", timeout=0.1, tries=2)
    with pytest.raises(ValueError):
        link.param_set("SYS_FAILURE_EN", 1.5)          # not an integer: refused before sending


def test_an_older_param_value_queued_before_the_set_is_not_taken_for_its_echo(vehicle_link):
    # PARAM_VALUE has no request id: an answer left queued from before the set was read as its
    # echo, a false "kept 2.5 instead of 3" (the signing test's one "kept 0.5 instead of 0" was
    # most likely that; not verified). Only what is queued is read first: one still in flight
    # can still be taken
    link, veh = vehicle_link()
    assert link.param_get("MIS_TAKEOFF_ALT").value == 2.5
    veh._value("MIS_TAKEOFF_ALT")                  # an answer to nothing this client is doing now
    assert select.select([link._sock], [], [], 2.0)[0], "the old answer never reached the link"
    assert link.param_set("MIS_TAKEOFF_ALT", 3.0).value == 3.0
    assert veh.params["MIS_TAKEOFF_ALT"][1] == 3.0


def test_a_plant_parameter_at_the_plants_own_address():
    """The vehicle streams to our port; the plant answers at its own (here a second fake)."""
    with Link("udpin:127.0.0.1:0", heartbeat_hz=0) as link:
        veh = FakeVehicle(link.local_address[1])
        plant = FakeVehicle()        # no GCS port: answers whoever talks to it
        veh.start()
        plant.start()
        try:
            link.wait_heartbeat(2.0)
            pv = link.param_set("SIM_WIND_FX", 1.5, target_component=25, param_type=F32,
                                to=("127.0.0.1", plant.port))
            assert pv.value == 1.5 and pv.component == 25
            assert plant.plant_params["SIM_WIND_FX"] == 1.5 and veh.plant_params["SIM_WIND_FX"] == 0.0
            assert link.addresses[(1, 25)] == ("127.0.0.1", plant.port)
        finally:
            veh.close()
            plant.close()
