"""PX4's bytewise encoding of integer parameters (the int's bytes in PARAM_VALUE's float),
the cast encoding of ArduPilot, and who uses which."""
from __future__ import annotations

import math
import struct

import pytest

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.params import param_decode, param_encode, uses_bytewise

I32, F32 = mavlink2.MAV_PARAM_TYPE_INT32, mavlink2.MAV_PARAM_TYPE_REAL32


@pytest.mark.parametrize("value", [0, 1, -1, 7, 2**31 - 1, -(2**31)])
def test_int32_bytewise_round_trip(value):
    wire = param_encode(value, I32, bytewise=True)
    assert struct.pack("<f", wire) == struct.pack("<i", value)   # PX4: the int's bytes in the float
    assert param_decode(wire, I32, bytewise=True) == value


def test_small_int_types_bytewise_and_cast():
    w = param_encode(200, mavlink2.MAV_PARAM_TYPE_UINT8)
    assert struct.pack("<f", w)[:1] == bytes([200])
    assert param_decode(w, mavlink2.MAV_PARAM_TYPE_UINT8) == 200
    assert param_encode(3, I32, bytewise=False) == 3.0         # ArduPilot style
    assert param_decode(3.0, I32, bytewise=False) == 3


def test_float_params_pass_through_and_bad_ints_raise():
    assert param_encode(2.5, F32) == 2.5 and param_decode(2.5, F32) == 2.5
    assert math.isnan(param_encode(math.nan, F32))
    with pytest.raises(ValueError, match="not an integer"):
        param_encode(1.5, I32)
    with pytest.raises(ValueError, match="out of range"):
        param_encode(300, mavlink2.MAV_PARAM_TYPE_UINT8)
    with pytest.raises(ValueError):
        param_encode(math.nan, I32)


def test_bytewise_for_px4_and_generic_not_ardupilot():
    assert uses_bytewise(mavlink2.MAV_AUTOPILOT_PX4) and uses_bytewise(mavlink2.MAV_AUTOPILOT_GENERIC)
    assert uses_bytewise(None)
    assert not uses_bytewise(mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA)
