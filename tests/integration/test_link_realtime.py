"""Real time: the plant paces itself to the wall clock times the speed factor, and the
autopilot's sensor timeout scales with the same factor."""
import re
import signal
import time

from pymavlink.dialects.v20 import common as mavlink2

SPEED = 2.0


def _tick(ln):
    return int(ln.plant_param("SIM_TICK").value), time.monotonic()


def test_realtime_pacing_and_scaled_sensor_timeout(link_factory):
    ln = link_factory(realtime=True, speed=SPEED, airborne=2.0, plant_args=["--state-rate", "50"])
    ln.start_plant()
    ln.start_autopilot()
    ln.wait_sensors()
    k0, w0 = _tick(ln)
    ln.gcs.spin(1.5)
    k1, w1 = _tick(ln)
    rate = (k1 - k0) / 500.0 / (w1 - w0)
    assert abs(rate - SPEED) < 0.15 * SPEED, rate
    assert ln.plant_param("SIM_SPEEDUP").value == SPEED
    # ground truth to the plant's peers (we are one now): NED, altitude AMSL over a 488 m home
    truth = ln.gcs.wait_for(lambda m: m.get_type() == "HIL_STATE_QUATERNION" and m.get_srcComponent() == 25,
                            2.0)
    assert truth.time_usec % 2000 == 0
    assert 488000 <= truth.alt < 495000
    assert abs(sum(q * q for q in truth.attitude_quaternion) - 1.0) < 1e-5
    hb = ln.gcs.wait_heartbeat(3.0)
    assert hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    ln.plant.send_signal(signal.SIGKILL)
    killed = time.monotonic()
    lost = ln.wait_text(lambda text: text.startswith("Sensor data lost"), 5.0)
    assert lost.time - killed < 0.1 / SPEED + 0.075   # 100 ms of sim time = 50 ms wall
    assert 100 <= int(re.search(r"(\d+) ms", lost.text).group(1)) < 140
