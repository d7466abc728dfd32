"""A rotor failure injected over MAVLink reaches the plant -- addressed to the plant component
or to the autopilot, both through the autopilot, which lets it pass only with
SYS_FAILURE_EN = 1; the plant's own port refuses it from anyone but its autopilot -- and the
autopilot's FDD finds it from the sensor data alone."""
import re

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from ftsitl.mavlink.ports import PLANT_COMPID
from groundstation.link import ParamRejected

HOLD = 500   # control tick (1 s) at which the plant waits for the injection
AIRBORNE = (["--airborne", "--initial-position", "0,0,2.5", "--seed", "2", "--hold-tick", str(HOLD)],
            ["--start-airborne", "0,0,2.5"])


def _held_at(ln, tick):
    for _ in range(100):
        if int(ln.plant_param("SIM_TICK").value) == tick:
            return
        ln.gcs.spin(0.1)
    raise AssertionError(f"the plant did not reach tick {tick}:\n" + ln.stderr())


def _release(ln):
    """Releases the held plant; returns the link clock before, from when the FDD's text counts
    (unpaced, it can come with the PARAM_VALUE of the release, before _fdd_text looks)."""
    t0 = ln.gcs.clock()
    pv = ln.gcs.param_set("SIM_HOLD_TICK", -1, target_component=PLANT_COMPID,
                          param_type=mavlink2.MAV_PARAM_TYPE_REAL32, tries=6)   # through the autopilot
    assert pv.value == -1.0
    return t0


def _fdd_text(ln, rotor, since, timeout=20.0):
    m = ln.wait_text(lambda text: text.startswith(f"FDD: rotor {rotor} lost"), timeout, since=since)
    assert re.match(rf"FDD: rotor {rotor} lost, FT control from t=1\.\d+s", m.text), m.text
    assert m.severity == mavlink2.MAV_SEVERITY_CRITICAL
    hb = ln.gcs.wait_heartbeat(3.0)
    assert hb.system_status == mavlink2.MAV_STATE_CRITICAL
    return m


def test_failure_for_the_plant_passes_only_through_the_autopilot_with_failure_injection_on(link_factory):
    ln = link_factory(plant_args=AIRBORNE[0], autopilot_args=AIRBORNE[1])
    ln.start_plant()
    ln.start_autopilot()
    ln.wait_sensors()
    _held_at(ln, HOLD)

    def inject(**to):
        return ln.gcs.command_long(mavlink2.MAV_CMD_INJECT_FAILURE, [101, mavlink2.FAILURE_TYPE_OFF, 3, 0],
                                   target_component=PLANT_COMPID, tries=3, timeout=0.5, check=False, **to)
    assert inject(to=ln.plant_addr).result is None       # the plant's port: a stranger, not answered
    assert inject().result == mavlink2.MAV_RESULT_DENIED  # routed: SYS_FAILURE_EN = 0
    with pytest.raises(ParamRejected):                    # nor as a plant parameter
        ln.gcs.param_set("SIM_ROT3_EFF", 0.0, target_component=PLANT_COMPID, tries=3,
                         param_type=mavlink2.MAV_PARAM_TYPE_REAL32)
    assert ln.plant_param("SIM_ROT3_EFF").value == 1.0
    ln.gcs.param_set("SYS_FAILURE_EN", 1, param_type=mavlink2.MAV_PARAM_TYPE_INT32)
    assert inject().result == mavlink2.MAV_RESULT_ACCEPTED
    assert ln.plant_param("SIM_ROT3_EFF").value == 0.0
    _fdd_text(ln, 3, since=_release(ln))


def test_failure_sent_to_the_autopilot_is_forwarded_only_when_enabled(link_factory):
    ln = link_factory(plant_args=AIRBORNE[0], autopilot_args=AIRBORNE[1])
    ln.start_plant()
    ln.start_autopilot()
    ln.wait_sensors()
    _held_at(ln, HOLD)
    def inject():
        return ln.gcs.command_long(mavlink2.MAV_CMD_INJECT_FAILURE, [101, mavlink2.FAILURE_TYPE_OFF, 1, 0],
                                   tries=10, check=False).result
    assert inject() == mavlink2.MAV_RESULT_DENIED           # SYS_FAILURE_EN = 0
    assert ln.plant_param("SIM_ROT1_EFF").value == 1.0
    pv = ln.gcs.param_set("SYS_FAILURE_EN", 1, param_type=mavlink2.MAV_PARAM_TYPE_INT32)   # bytewise, as PX4
    assert pv.value == 1 and pv.component == 1
    assert inject() == mavlink2.MAV_RESULT_ACCEPTED   # the same command, relayed from the plant
    # parameters of the plant through the autopilot's routing
    routed = ln.plant_param("SIM_ROT1_EFF", via_autopilot=True)
    assert routed.component == PLANT_COMPID and routed.value == 0.0
    _fdd_text(ln, 1, since=_release(ln))
    assert "injected: rotor(s) 1 effectiveness 0" in ln.log("plant")
