"""A rotor failure injected over MAVLink reaches the plant -- sent directly to the plant
component, or to the autopilot, which forwards it when SYS_FAILURE_EN = 1 -- and the
autopilot's FDD finds it from the sensor data alone."""
import re

from conftest import int_param
from pymavlink.dialects.v20 import common as mavlink2

HOLD = 500   # control tick (1 s) at which the plant waits for the injection
AIRBORNE = (["--airborne", "--initial-position", "0,0,2.5", "--seed", "2", "--hold-tick", str(HOLD)],
            ["--start-airborne", "0,0,2.5"])


def _held_at(ln, tick):
    for _ in range(100):
        m = ln.gcs.read_param("SIM_TICK", (1, 25), ln.plant_addr)
        if m is not None and int(m.param_value) == tick:
            return
        ln.gcs.pump(timeout=0.1)
    raise AssertionError(f"the plant did not reach tick {tick}:\n" + ln.stderr())


def _release(ln):
    m = ln.gcs.set_param("SIM_HOLD_TICK", -1.0, mavlink2.MAV_PARAM_TYPE_REAL32, (1, 25), ln.plant_addr)
    assert m is not None and m.param_value == -1.0


def _fdd_text(ln, rotor, timeout=20.0):
    m = ln.gcs.pump(lambda m: m.get_type() == "STATUSTEXT" and m.text.startswith("FDD:"), timeout)
    assert m is not None, "no FDD report:\n" + ln.stderr()
    assert re.match(rf"FDD: rotor {rotor} lost, FT control from t=1\.\d+s", m.text), m.text
    assert m.severity == mavlink2.MAV_SEVERITY_CRITICAL
    hb = ln.gcs.pump(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 3.0)
    assert hb.system_status == mavlink2.MAV_STATE_CRITICAL
    return m


def test_failure_injected_directly_at_the_plant_is_detected(link_factory):
    ln = link_factory(plant_args=AIRBORNE[0], autopilot_args=AIRBORNE[1])
    ln.start_plant()
    ln.start_autopilot()
    ln.wait_sensors()
    _held_at(ln, HOLD)
    result = ln.gcs.command(mavlink2.MAV_CMD_INJECT_FAILURE, 101, mavlink2.FAILURE_TYPE_OFF, 3, 0,
                            target=(1, 25), addr=ln.plant_addr)
    assert result == mavlink2.MAV_RESULT_ACCEPTED
    eff = ln.gcs.read_param("SIM_ROT3_EFF", (1, 25), ln.plant_addr)
    assert eff.param_value == 0.0
    _release(ln)
    _fdd_text(ln, 3)


def test_failure_sent_to_the_autopilot_is_forwarded_only_when_enabled(link_factory):
    ln = link_factory(plant_args=AIRBORNE[0], autopilot_args=AIRBORNE[1])
    ln.start_plant()
    ln.start_autopilot()
    ln.wait_sensors()
    _held_at(ln, HOLD)
    inject = (mavlink2.MAV_CMD_INJECT_FAILURE, 101, mavlink2.FAILURE_TYPE_OFF, 1, 0)
    assert ln.gcs.command(*inject) == mavlink2.MAV_RESULT_DENIED           # SYS_FAILURE_EN = 0
    assert ln.gcs.read_param("SIM_ROT1_EFF", (1, 25), ln.plant_addr).param_value == 1.0
    m = ln.gcs.set_param("SYS_FAILURE_EN", int_param(1), mavlink2.MAV_PARAM_TYPE_INT32, (1, 1), ln.gcs.autopilot)
    assert m is not None and m.param_value == int_param(1)
    assert ln.gcs.command(*inject) == mavlink2.MAV_RESULT_ACCEPTED   # the same command, relayed from the plant
    # parameters of the plant through the autopilot's routing
    routed = ln.gcs.read_param("SIM_ROT1_EFF", (1, 25), ln.gcs.autopilot)
    assert routed is not None and routed.get_srcComponent() == 25 and routed.param_value == 0.0
    _release(ln)
    _fdd_text(ln, 1)
    assert "injected: rotor(s) 1 effectiveness 0" in (ln.tmp / "plant.err").read_text()
