"""What the link's transactions give back (CommandResult, ParamValue) and the names of the
numbers on the wire (commands, results, parameter types, PX4 modes)."""
from __future__ import annotations

import pytest

from groundstation.link import (CommandResult, LinkError, ParamValue, command_name, mavlink2, px4_mode,
                                px4_mode_name)


def test_command_result_names():
    assert CommandResult(400, mavlink2.MAV_RESULT_ACCEPTED, 1, 0.1).ok
    assert CommandResult(400, mavlink2.MAV_RESULT_ACCEPTED, 1, 0.1).result_name == "ACCEPTED"
    rejected = CommandResult(400, mavlink2.MAV_RESULT_TEMPORARILY_REJECTED, 1, 0.1)
    assert rejected.result_name == "TEMPORARILY_REJECTED"
    res = CommandResult(400, None, 4, 2.0)
    assert not res.ok and res.result_name == "TIMEOUT" and res.timeout_s is None
    assert CommandResult(400, 77, 1, 0.1).result_name == "77"


def test_param_type_and_command_names():
    assert ParamValue("X", 1, mavlink2.MAV_PARAM_TYPE_INT32, 0, 1, 1).type_name == "INT32"
    assert ParamValue("X", 1.0, mavlink2.MAV_PARAM_TYPE_REAL32, 0, 1, 1).type_name == "REAL32"
    assert ParamValue("X", 1.0, 99, 0, 1, 1).type_name == "99"
    assert command_name(400) == "COMPONENT_ARM_DISARM" and command_name(176) == "DO_SET_MODE"
    assert command_name(65000) == "65000"


@pytest.mark.parametrize("name,main_sub", [("AUTO.MISSION", (4, 4)), ("mission", (4, 4)), ("HOLD", (4, 3)),
                                           ("auto.loiter", (4, 3)), ("RTL", (4, 5)), ("LAND", (4, 6)),
                                           ("TAKEOFF", (4, 2)), ("OFFBOARD", (6, 0)), ("POSCTL", (3, 0))])
def test_px4_mode_names(name, main_sub):
    assert px4_mode(name) == main_sub


def test_unknown_mode_is_a_link_error_listing_the_names():
    with pytest.raises(LinkError, match="unknown mode 'CIRCLE'.*AUTO.MISSION"):
        px4_mode("CIRCLE")


def test_custom_mode_decoding():
    for name in ("AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.MISSION", "AUTO.RTL", "AUTO.LAND", "OFFBOARD"):
        main, sub = px4_mode(name)
        assert px4_mode_name(main << 16 | sub << 24) == name
    assert px4_mode_name(9 << 16) == "custom 9/0"
