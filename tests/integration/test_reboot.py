"""A way back after a loss or a crash (issue 15 item 1): ``groundstation reboot``
(MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN to the autopilot, then to the plant) on the real processes.

Fly, lose a rotor, land on three, restore it: arming is refused ("rotor 2 lost") until the
reboot, then the vehicle flies again on four rotors. Crash it: arming is refused with the
crash as the reason, a reboot puts it back on the ground, whole, and it flies again."""
from __future__ import annotations

import pytest
from gs_cli import gs, ok

from groundstation.harness.vehicle import SitlVehicle


def until(vehicle, pred, what: str, sim_s: float = 240.0):
    """``pred`` within ``sim_s`` of simulation time (SitlVehicle.wait_until), or the test fails."""
    if not vehicle.wait_until(pred, sim_s):
        pytest.fail(f"not within {sim_s:g} s of simulation time (at {vehicle.sim_time():.1f} s): {what}\n"
                    + vehicle.logs())


def armed(vehicle) -> bool:
    """The autopilot's armed bit in its latest HEARTBEAT (the link read for 0.1 s first)."""
    vehicle.gcs.spin(0.1)
    return bool(vehicle.gcs.heartbeat_of().base_mode & 128)


@pytest.fixture
def vehicle(tmp_path):
    v = SitlVehicle(tmp_path, speed=4.0, die_with_parent=True).start()
    yield v
    v.stop()


def test_reboot_after_a_rotor_loss_and_after_a_crash(capsys, vehicle):
    u = ("--url", vehicle.mavlink_url, "--timeout", "10")
    height = lambda: vehicle.truth().height_m       # noqa: E731
    ok(capsys, "arm", *u)
    ok(capsys, "takeoff", 2.5, *u)
    until(vehicle, lambda: height() > 2.2, "2.5 m up")
    t0 = vehicle.gcs.clock()
    vehicle.inject_failure(2)                       # through the autopilot (SYS_FAILURE_EN = 1)
    st = vehicle.gcs.wait_statustext(lambda s: s.text.startswith("FDD: rotor 2 lost"), 60.0, since=t0)
    assert st is not None, vehicle.logs()
    ok(capsys, "land", *u)
    until(vehicle, lambda: height() < 0.05 and not armed(vehicle), "landed, disarmed", 360)
    vehicle.inject_failure(2, effectiveness=1.0)    # the rotor repaired
    rc, text = gs(capsys, "arm", *u)
    assert rc == 2 and "rotor 2 lost" in text       # the FDD's decision stays until a reboot
    vehicle.gcs.spin(0.2)                           # read what queued up (a full buffer drops texts)
    t0 = vehicle.gcs.clock()
    assert "reboot: ACCEPTED" in ok(capsys, "reboot", *u)
    st = vehicle.gcs.wait_statustext(lambda s: s.text.startswith("Rebooted"), 60.0, since=t0)
    assert st is not None, vehicle.logs()
    until(vehicle, lambda: gs(capsys, "arm", *u)[0] == 0, "armed again after the reboot", 120)
    ok(capsys, "takeoff", 2.5, *u)
    until(vehicle, lambda: height() > 2.2, "2.5 m up on four rotors")
    # a crash: all rotors off in the air
    t0 = vehicle.gcs.clock()
    vehicle.inject_failure(0)
    st = vehicle.gcs.wait_statustext(lambda s: "crashed" in s.text, 60.0, since=t0)
    assert st is not None, vehicle.logs()
    until(vehicle, lambda: not armed(vehicle), "disarmed by the crash")
    rc, text = gs(capsys, "arm", *u)
    assert rc == 2 and "crashed" in text, text
    rc, text = gs(capsys, "takeoff", 3, *u)
    assert rc == 2 and "not armed" in text, text
    vehicle.gcs.spin(0.2)                           # read what queued up (a full buffer drops texts)
    t0 = vehicle.gcs.clock()
    assert "reboot: ACCEPTED" in ok(capsys, "reboot", *u)
    st = vehicle.gcs.wait_statustext(lambda s: s.text.startswith("Plant: rebooted"), 60.0, since=t0)
    assert st is not None, vehicle.logs()
    until(vehicle, lambda: height() < 0.05, "back on the ground at home")
    until(vehicle, lambda: gs(capsys, "arm", *u)[0] == 0, "armed after the crash and the reboot", 120)
    ok(capsys, "takeoff", 2.0, *u)
    until(vehicle, lambda: height() > 1.8, "flying again after the crash")
