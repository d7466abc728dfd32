"""The link's errors: typed, one line, naming the command, the vehicle, the URL and the
vehicle's reason; a command timeout gives the tries and the per-try wait."""
from __future__ import annotations

import pytest

from groundstation.link import (CommandDenied, CommandError, CommandFailed, CommandResult, CommandTimeout,
                                CommandUnsupported, LinkError, LinkTimeout, ParamNotFound, ParamRejected,
                                ParamValue, command_error, mavlink2)


@pytest.mark.parametrize("result,cls,text", [
    (mavlink2.MAV_RESULT_DENIED, CommandDenied,
     "COMPONENT_ARM_DISARM (400) denied by 1/1: not on the ground"),
    (mavlink2.MAV_RESULT_UNSUPPORTED, CommandUnsupported, "is not supported by 1/1"),
    (mavlink2.MAV_RESULT_FAILED, CommandFailed, "failed by 1/1"),
    (mavlink2.MAV_RESULT_TEMPORARILY_REJECTED, CommandFailed, "temporarily rejected"),
    (None, CommandTimeout,
     "no COMMAND_ACK from 1/1 at udpin:0.0.0.0:14550 after 4 tries (0.5 s each, 2.0 s)"),
])
def test_command_errors_are_typed_one_liners(result, cls, text):
    reason = "not on the ground" if result == mavlink2.MAV_RESULT_DENIED else None
    res = CommandResult(400, result, 4, 2.0, reason=reason, timeout_s=0.5)
    err = command_error(res, "udpin:0.0.0.0:14550")
    assert isinstance(err, cls) and text in str(err) and "\n" not in str(err)
    assert err.cmd_result is res and err.command == 400 and err.result == result and err.reason == reason


def test_the_hierarchy():
    assert isinstance(CommandTimeout("x", CommandResult(1, None, 1, 0)), LinkTimeout)
    assert issubclass(CommandTimeout, CommandError) and issubclass(CommandError, LinkError)
    assert issubclass(ParamNotFound, LinkTimeout)
    pv = ParamValue("X", 3.0, mavlink2.MAV_PARAM_TYPE_REAL32, 0, 1, 1)
    err = ParamRejected("kept 3", pv, "too big")
    assert isinstance(err, LinkError) and err.value is pv and err.reason == "too big"


def test_a_timeout_without_the_per_try_wait_still_reads_well():
    err = command_error(CommandResult(22, None, 2, 1.04), "udpout:127.0.0.1:14540")
    assert str(err) == ("NAV_TAKEOFF (22): no COMMAND_ACK from 1/1 at udpout:127.0.0.1:14540 "
                        "after 2 tries (1.0 s)")
