"""Never hang: killing either process leaves the other alive and responsive, the loss is
reported, and a restart resumes the flight."""
import re
import signal
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.gcs.telemetry import SENSOR_BITS
from ftsitl.mavlink.ports import PLANT_COMPID
from groundstation.link import CommandTimeout

AIRBORNE = (["--airborne", "--initial-position", "0,0,2.5", "--seed", "4"], ["--start-airborne", "0,0,2.5"])


def _tick(ln):
    return int(ln.plant_param("SIM_TICK").value)


def test_killing_the_plant_is_reported_within_100ms_and_a_restart_resumes(link_factory):
    ln = link_factory(plant_args=AIRBORNE[0], autopilot_args=AIRBORNE[1] + ["--speed", "1"])
    ln.start_plant()
    ln.start_autopilot()
    ln.wait_sensors()
    while _tick(ln) < 1000:     # fly a while (lockstep, unpaced)
        pass
    ln.plant.send_signal(signal.SIGKILL)
    killed = time.monotonic()
    ln.plant.wait(timeout=5)
    lost = ln.wait_text(lambda text: text.startswith("Sensor data lost"), 5.0)
    # speed factor 1: 100 ms of sim time = 100 ms wall after the last sample
    assert lost.time - killed < 0.15
    gap_ms = int(re.search(r"(\d+) ms", lost.text).group(1))
    assert 100 <= gap_ms < 120
    assert lost.severity == mavlink2.MAV_SEVERITY_CRITICAL
    st = ln.gcs.wait_for("SYS_STATUS", 2.0)
    assert st.onboard_control_sensors_health & SENSOR_BITS == 0
    assert st.onboard_control_sensors_present & SENSOR_BITS == SENSOR_BITS
    hb = ln.gcs.wait_heartbeat(3.0)
    assert hb.system_status == mavlink2.MAV_STATE_EMERGENCY   # still serving the GCS
    assert ln.gcs.param_get("MDL_W_MAX").value == 400.0
    # the plant comes back
    ln.start_plant(tag="plant2")
    ln.wait_text(lambda text: text == "Sensor data back", 60.0)
    assert "Simulator restarted (its time went back)" in ln.texts()
    ln.gcs.wait_for(lambda m: m.get_type() == "SYS_STATUS"
                    and m.onboard_control_sensors_health & SENSOR_BITS == SENSOR_BITS, 5.0)
    k1 = _tick(ln)
    ln.gcs.spin(0.3)
    assert _tick(ln) > k1   # flying again


def test_killing_the_autopilot_leaves_the_plant_serving(link_factory):
    ln = link_factory(plant_args=AIRBORNE[0] + ["--ap-timeout", "0.3"], autopilot_args=AIRBORNE[1])
    ln.start_plant()
    ln.start_autopilot()
    ln.wait_sensors()
    assert _tick(ln) > 0
    ln.autopilot.send_signal(signal.SIGKILL)
    ln.autopilot.wait(timeout=5)
    ln.gcs.spin(0.6)
    k1 = _tick(ln)
    ln.gcs.spin(0.5)
    assert _tick(ln) == k1            # lockstep: waiting for the autopilot, not stepping
    assert ln.plant.poll() is None
    assert ln.plant_param("SIM_ROT2_EFF").value == 1.0   # reads are answered to anyone
    with pytest.raises(CommandTimeout):                  # commands only from its autopilot (or signed)
        ln.gcs.command_long(mavlink2.MAV_CMD_INJECT_FAILURE, [101, 1, 2, 0], target_component=PLANT_COMPID,
                            to=ln.plant_addr, tries=2, timeout=0.3)
    assert ln.plant_param("SIM_ROT2_EFF").value == 1.0
    assert "autopilot silent" in ln.log("plant")
    ln.start_autopilot(tag="autopilot2")
    deadline = time.monotonic() + 60
    while _tick(ln) <= k1:
        assert time.monotonic() < deadline, ln.stderr()
        ln.gcs.spin(0.2)
    assert "autopilot is back" in ln.log("plant")
