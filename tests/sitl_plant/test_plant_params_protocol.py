"""The plant's parameter protocol (sitl_plant/node/params_protocol.py) on a real SIM_* set,
without sockets: messages in, messages out."""
import os

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from sitl_plant.airframe import default_airframe  # noqa: E402
from sitl_plant.node.params_protocol import ParamProtocol  # noqa: E402
from sitl_plant.node.process import PlantNode  # noqa: E402
from sitl_plant.world import World  # noqa: E402

R = mavlink2


@pytest.fixture
def node():
    """A plant node that is not run (no socket): its SIM_* set is the real one."""
    return PlantNode(World(default_airframe(), seed=0))


@pytest.fixture
def proto(node):
    return ParamProtocol(node.params, R.MAVLink(None, 1, 25), dict(param_sets=0, unhandled=0))


def read(name, index=-1):
    return R.MAVLink_param_request_read_message(1, 25, name.encode(), index)


def set_(name, value):
    return R.MAVLink_param_set_message(1, 25, name.encode(), value, R.MAV_PARAM_TYPE_REAL32)


def test_list_sends_every_parameter_with_count_and_index(proto):
    out, note = proto.handle(R.MAVLink_param_request_list_message(1, 25))
    n = len(proto.params)
    assert note is None and len(out) == n
    assert [m.param_index for m in out] == list(range(n))
    assert {m.param_count for m in out} == {n}
    assert [m.param_id for m in out] == proto.params.names()
    assert {m.param_type for m in out} == {R.MAV_PARAM_TYPE_REAL32}


def test_read_by_name_or_index(proto, node):
    node.tick = 7
    [m], _ = proto.handle(read("SIM_TICK"))
    assert (m.param_id, m.param_value) == ("SIM_TICK", 7.0)
    i = proto.params.index["SIM_ROT2_EFF"]
    [m], _ = proto.handle(read("", i))
    assert (m.param_id, m.param_index, m.param_value) == ("SIM_ROT2_EFF", i, 1.0)
    assert proto.handle(read("SIM_NOPE")) == ([], None)
    assert proto.handle(read("", len(proto.params))) == ([], None)


def test_set_applies_and_answers_the_value_in_force(proto, node):
    out, note = proto.handle(set_("SIM_ROT3_EFF", 0.25))
    assert [m.get_type() for m in out] == ["PARAM_VALUE"]
    assert out[0].param_value == 0.25 and node.world.rotor_effectiveness[2] == 0.25
    assert note == "SIM_ROT3_EFF = 0.25" and proto.stats["param_sets"] == 1
    out, note = proto.handle(set_("SIM_HOLD_TICK", 1000))
    assert node.hold_tick == 1000 and out[-1].param_value == 1000.0


@pytest.mark.parametrize("name, value, why", [("SIM_ROT1_EFF", 2.0, "outside"),
                                              ("SIM_TICK", 3.0, "read only"),
                                              ("SIM_WIND_FORM", 1.5, "not an integer"),
                                              ("SIM_WIND_FX", float("nan"), "outside")])
def test_a_refused_set_says_why_and_answers_the_old_value(proto, name, value, why):
    before = proto.params.get(name)
    out, note = proto.handle(set_(name, value))
    assert note is None
    assert [m.get_type() for m in out] == ["STATUSTEXT", "PARAM_VALUE"]
    assert out[0].severity == R.MAV_SEVERITY_WARNING
    assert out[0].text.startswith("plant: ") and why in out[0].text
    assert out[1].param_id == name and out[1].param_value == pytest.approx(before)
    assert proto.params.get(name) == pytest.approx(before)


def test_an_unknown_name_is_counted_and_not_answered(proto):
    assert proto.handle(set_("SIM_NOPE", 1.0)) == ([], None)
    assert proto.stats == dict(param_sets=0, unhandled=1)


def test_other_messages_are_refused_loudly(proto):
    with pytest.raises(ValueError):
        proto.handle(R.MAVLink_heartbeat_message(0, 0, 0, 0, 0, 3))
