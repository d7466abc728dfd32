"""groundstation.harness.vehicle.SitlVehicle, through the plugin's ``sitl_vehicle`` fixture:
real plant and autopilot processes on free loopback ports, every helper checked against what
the vehicle says over MAVLink (pymavlink on the user's port, the plant's parameters, its
ground truth). Every wait is bounded."""
from __future__ import annotations

import math
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from groundstation.harness.sitl import SitlError  # noqa: E402
from groundstation.harness.vehicle import SitlVehicle, Truth  # noqa: E402
from groundstation.link import ParamRejected  # noqa: E402

R = mavutil.mavlink


def _heartbeat(url):
    """The autopilot's next HEARTBEAT heard by pymavlink on ``url``."""
    m = mavutil.mavlink_connection(url, source_system=255)
    try:
        hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=10,
                          condition="HEARTBEAT.get_srcComponent() == 1")
        assert hb is not None, "no heartbeat on " + url
        return hb
    finally:
        m.close()


def test_a_ready_vehicle_speaks_on_its_url_with_its_sysid(sitl_vehicle):
    v = sitl_vehicle
    assert v.running() and len(set(v.ports.values())) == 4
    assert v.mavlink_url == f"udpin:127.0.0.1:{v.ports['user']}"
    assert v.mavsdk_url == f"udpin://0.0.0.0:{v.ports['user']}"
    hb = _heartbeat(v.mavlink_url)
    assert hb.get_srcSystem() == v.sysid == v.instance + 1
    assert (hb.type, hb.autopilot) == (R.MAV_TYPE_QUADROTOR, R.MAV_AUTOPILOT_PX4)
    # ready: the pre-arm bit was healthy before the test began
    st = v.gcs.last["SYS_STATUS"]
    assert st.onboard_control_sensors_health & R.MAV_SYS_STATUS_PREARM_CHECK


@pytest.mark.sitl(params={"MIS_TAKEOFF_ALT": 1.5, "SIM_WIND_TURB": 0.03, "SIM_DIST_TQ": 0.01}, seed=7)
def test_marker_params_and_seed_are_in_force_from_the_start(sitl_vehicle):
    v = sitl_vehicle
    assert v.params == {"MIS_TAKEOFF_ALT": 1.5, "SIM_WIND_TURB": 0.03, "SIM_DIST_TQ": 0.01}
    assert v.gcs.param_get("MIS_TAKEOFF_ALT").value == pytest.approx(1.5)
    assert v.sim_param("SIM_WIND_TURB") == pytest.approx(0.03)
    assert v.sim_param("SIM_DIST_TQ") == pytest.approx(0.01)
    assert v.sim_param("SIM_HOLD_TICK") == -1.0            # released after they were set
    assert "--seed 7" in " ".join(v.sitl.plant_command())


@pytest.mark.sitl(airborne=2.5)
def test_truth_and_wait_sim_follow_the_simulation_clock(sitl_vehicle):
    v = sitl_vehicle
    t0 = v.sim_time()
    truth = v.truth()
    assert isinstance(truth, Truth) and truth.time_s >= t0
    assert truth.height_m == pytest.approx(2.5, abs=0.3)            # hovering where it started
    assert math.dist(truth.position_ned[:2], (0.0, 0.0)) < 0.3
    assert sum(q * q for q in truth.attitude_q) == pytest.approx(1.0, abs=1e-5)
    reached = v.wait_sim(1.5)
    assert reached >= truth.time_s + 1.5 - 0.021                      # 50 Hz truth: one sample late at most
    assert v.truth().time_s >= reached
    with pytest.raises(ValueError):
        v.wait_sim(-1.0)
    start = v.sim_time()                                              # wait_until: a predicate of the
    assert v.wait_until(lambda: v.sim_time() >= start + 0.5, 5.0)     # simulation clock holds in time,
    assert v.sim_time() >= start + 0.5
    start = v.sim_time()                                              # and one that never holds gives
    assert not v.wait_until(lambda: False, 0.5)                       # up once its budget is spent
    assert v.sim_time() >= start + 0.5
    with pytest.raises(ValueError):
        v.wait_until(lambda: True, float("nan"))


@pytest.mark.sitl(airborne=2.5)
def test_inject_failure_sets_partial_and_healthy_rotors_and_refuses_bad_values(sitl_vehicle):
    v = sitl_vehicle
    with pytest.raises(ValueError, match="rotor"):
        v.inject_failure(5)
    with pytest.raises(ValueError, match="effectiveness"):
        v.inject_failure(1, effectiveness=1.5)
    v.inject_failure(3, effectiveness=0.6)                           # partial: FAILURE_TYPE_WRONG
    assert v.sim_param("SIM_ROT3_EFF") == pytest.approx(0.6)
    v.inject_failure(3, effectiveness=1.0)                           # healthy again: FAILURE_TYPE_OK
    assert v.sim_param("SIM_ROT3_EFF") == 1.0


@pytest.mark.sitl(airborne=2.5)
def test_inject_failure_is_detected_by_the_fdd(sitl_vehicle):
    # a total loss on a vehicle that had none before
    v = sitl_vehicle
    v.wait_sim(1.0)
    t0 = v.gcs.clock()
    v.inject_failure(3)
    assert v.sim_param("SIM_ROT3_EFF") == 0.0
    st = v.gcs.wait_statustext(lambda s: s.text.startswith("FDD: rotor 3 lost"), 20.0, since=t0)
    assert st is not None and st.text.startswith("FDD: rotor 3 lost"), v.logs()


@pytest.mark.sitl(airborne=2.5)
def test_a_total_loss_right_after_a_partial_loss_and_its_restore_is_named_right(sitl_vehicle):
    # a fresh-clone CI run (issue 12): the restore of rotor 3 within ~0.1 s of its partial loss
    # read as rotor 1 lost ("loss 2.00") and was confirmed; a regain is no loss of the opposite
    # rotor (a switch to it can still come in closed loop, reverted: docs/fdd.md, round 3).
    # From FDD_EST_T on (the FDD's model error prior, the fit's inertia in use): before it, the
    # sequence loses the vehicle on some timings of the commands (docs/fdd.md, Round 7; in process:
    # test_closed_loop.py's repeat-detection test)
    v = sitl_vehicle
    v.wait_sim(2.5)
    t0 = v.gcs.clock()
    v.inject_failure(3, effectiveness=0.6)
    v.inject_failure(3, effectiveness=1.0)
    assert v.sim_param("SIM_ROT3_EFF") == 1.0
    v.inject_failure(3)
    st = v.gcs.wait_statustext(lambda s: s.text.startswith("FDD: rotor 3 lost"), 20.0, since=t0)
    assert st is not None, v.logs()
    assert v.gcs.wait_statustext(lambda s: s.text.startswith("FDD: rotor 3 loss confirmed"), 20.0,
                                 since=t0) is not None, v.logs()
    wrong = [s.text for s in v.gcs.statustexts
             if s.time >= t0 and s.text.startswith("FDD: rotor 1 loss confirmed")]
    assert not wrong, wrong


def test_set_wind_sets_the_plant_and_bad_values_are_refused(sitl_vehicle):
    v = sitl_vehicle
    v.set_wind(0.3, -0.2, 0.0, turbulence=0.05, correlation_time=2.0)
    got = [v.sim_param(n) for n in ("SIM_WIND_FORM", "SIM_WIND_FX", "SIM_WIND_FY", "SIM_WIND_FZ",
                                    "SIM_WIND_TURB", "SIM_WIND_TURB_TC", "SIM_WIND_T_OFF")]
    assert got == pytest.approx([1.0, 0.3, -0.2, 0.0, 0.05, 2.0, -1.0])
    v.set_wind()
    assert v.sim_param("SIM_WIND_FORM") == 0.0 and v.sim_param("SIM_WIND_TURB") == 0.0
    with pytest.raises(ValueError):
        v.set_wind(float("nan"))
    with pytest.raises(ParamRejected):
        v.set_wind(500.0)                                            # outside the plant's range
    v.check()                                                        # both processes still up


def test_reboot_restarts_the_simulation_and_keeps_mavlink_params(sitl_vehicle):
    v = sitl_vehicle
    v.wait_sim(2.0)
    v.gcs.param_set("MIS_ACC_RAD", 0.4)
    old = v.pids
    v.reboot()
    assert set(v.pids).isdisjoint(old) and v.running() and v.boots == 2
    assert v.sim_time() < 2.0                                        # started again at t = 0
    assert v.gcs.param_get("MIS_ACC_RAD").value == pytest.approx(0.4)
    assert _heartbeat(v.mavlink_url).get_srcSystem() == v.sysid   # the same port


def test_a_bad_parameter_is_a_clear_error_and_nothing_stays_running(tmp_path):
    v = SitlVehicle(tmp_path, params={"NO_SUCH_PARAM": 1.0}, die_with_parent=True)
    with pytest.raises(SitlError, match="NO_SUCH_PARAM"):
        v.start(timeout=60)
    assert not any(p.poll() is None for p in (v.sitl.plant, v.sitl.autopilot) if p is not None)
    v.stop()


def test_a_start_while_the_kernels_are_cold_waits_for_their_compile(tmp_path, monkeypatch):
    """start / reboot wait STARTUP_S, or kernel_cache.COLD_STARTUP_S while this version's
    kernels are not compiled yet (a first run compiles for 2-3 minutes); a timeout given wins."""
    from ftsitl import kernel_cache
    from groundstation.harness import vehicle as vm
    v = vm.SitlVehicle(tmp_path)
    boots = []
    monkeypatch.setattr(v, "_boot", boots.append)
    try:
        monkeypatch.setattr(kernel_cache, "is_warm", lambda: False)
        v.start()
        v.reboot()
        v.start(timeout=5.0)
        monkeypatch.setattr(kernel_cache, "is_warm", lambda: True)
        v.start()
    finally:
        v.stop()
    assert boots == [kernel_cache.COLD_STARTUP_S, kernel_cache.COLD_STARTUP_S, 5.0, vm.STARTUP_S]
