"""Real time: the plant paces itself to the wall clock times the speed factor, and the
autopilot's sensor timeout scales with the same factor."""
import re
import signal
import time

from pymavlink.dialects.v20 import common as mavlink2

SPEED = 2.0


def _tick(ln):
    m = ln.gcs.read_param("SIM_TICK", (1, 25), ln.plant_addr)
    assert m is not None, ln.stderr()
    return int(m.param_value), time.monotonic()


def test_realtime_pacing_and_scaled_sensor_timeout(link_factory):
    ln = link_factory(plant_args=["--realtime", "--speed", str(SPEED), "--airborne", "--initial-position", "0,0,2",
                                  "--state-rate", "50"],
                      autopilot_args=["--realtime", "--speed", str(SPEED), "--start-airborne", "0,0,2"])
    ln.start_plant()
    ln.start_autopilot()
    ln.wait_sensors()
    k0, w0 = _tick(ln)
    ln.gcs.pump(timeout=1.5)
    k1, w1 = _tick(ln)
    rate = (k1 - k0) / 500.0 / (w1 - w0)
    assert abs(rate - SPEED) < 0.15 * SPEED, rate
    act = ln.gcs.read_param("SIM_SPEEDUP", (1, 25), ln.plant_addr)
    assert act.param_value == SPEED
    # ground truth to the plant's peers (we are one now): NED, altitude AMSL over a 488 m home
    truth = ln.gcs.pump(lambda m: m.get_type() == "HIL_STATE_QUATERNION" and m.get_srcComponent() == 25, 2.0)
    assert truth is not None and truth.time_usec % 2000 == 0
    assert 488000 <= truth.alt < 495000
    assert abs(sum(q * q for q in truth.attitude_quaternion) - 1.0) < 1e-5
    hb = ln.gcs.pump(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 3)
    assert hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    ln.plant.send_signal(signal.SIGKILL)
    killed = time.monotonic()
    lost = ln.gcs.pump(lambda m: m.get_type() == "STATUSTEXT" and m.text.startswith("Sensor data lost"), 5.0)
    assert lost is not None
    assert ln.gcs.seen[-1][0] - killed < 0.1 / SPEED + 0.075   # 100 ms of sim time = 50 ms wall
    assert 100 <= int(re.search(r"(\d+) ms", lost.text).group(1)) < 140
