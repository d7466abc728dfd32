"""A way back after a loss or a crash (issue 15 item 1): ``groundstation reboot``
(MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN to the autopilot, then to the plant) on the real processes.

Fly, lose a rotor, land on three, restore it: arming is refused ("rotor 2 lost") until the
reboot, then the vehicle flies again on four rotors. Crash it: arming is refused with the
crash as the reason, a reboot puts it back on the ground, whole, and it flies again."""
from __future__ import annotations

import time

import pytest

from groundstation.cli import main
from groundstation.harness.vehicle import SitlVehicle


def gs(capsys, *argv) -> tuple[int, str]:
    capsys.readouterr()
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out + err


def ok(capsys, *argv) -> str:
    rc, text = gs(capsys, *argv)
    assert rc == 0, f"groundstation {' '.join(map(str, argv))}: {text}"
    return text


def until(pred, what: str, timeout: float = 60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        time.sleep(0.1)
    pytest.fail(f"not within {timeout:g} s: {what}")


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
    until(lambda: height() > 2.2, "2.5 m up")
    t0 = vehicle.gcs.clock()
    vehicle.inject_failure(2)                       # through the autopilot (SYS_FAILURE_EN = 1)
    st = vehicle.gcs.wait_statustext(lambda s: s.text.startswith("FDD: rotor 2 lost"), 20.0, since=t0)
    assert st is not None, vehicle.logs()
    ok(capsys, "land", *u)
    until(lambda: height() < 0.05 and not armed(vehicle), "landed, disarmed", 90)
    vehicle.inject_failure(2, effectiveness=1.0)    # the rotor repaired
    rc, text = gs(capsys, "arm", *u)
    assert rc == 2 and "rotor 2 lost" in text       # the FDD's decision stays until a reboot
    vehicle.gcs.spin(0.2)                           # read what queued up (a full buffer drops texts)
    t0 = vehicle.gcs.clock()
    assert "reboot: ACCEPTED" in ok(capsys, "reboot", *u)
    st = vehicle.gcs.wait_statustext(lambda s: s.text.startswith("Rebooted"), 10.0, since=t0)
    assert st is not None, vehicle.logs()
    until(lambda: gs(capsys, "arm", *u)[0] == 0, "armed again after the reboot", 30)
    ok(capsys, "takeoff", 2.5, *u)
    until(lambda: height() > 2.2, "2.5 m up on four rotors")
    # a crash: all rotors off in the air
    t0 = vehicle.gcs.clock()
    vehicle.inject_failure(0)
    st = vehicle.gcs.wait_statustext(lambda s: "crashed" in s.text, 30.0, since=t0)
    assert st is not None, vehicle.logs()
    until(lambda: not armed(vehicle), "disarmed by the crash")
    rc, text = gs(capsys, "arm", *u)
    assert rc == 2 and "crashed" in text, text
    rc, text = gs(capsys, "takeoff", 3, *u)
    assert rc == 2 and "not armed" in text, text
    vehicle.gcs.spin(0.2)                           # read what queued up (a full buffer drops texts)
    t0 = vehicle.gcs.clock()
    assert "reboot: ACCEPTED" in ok(capsys, "reboot", *u)
    st = vehicle.gcs.wait_statustext(lambda s: s.text.startswith("Plant: rebooted"), 10.0, since=t0)
    assert st is not None, vehicle.logs()
    until(lambda: height() < 0.05, "back on the ground at home")
    until(lambda: gs(capsys, "arm", *u)[0] == 0, "armed after the crash and the reboot", 30)
    ok(capsys, "takeoff", 2.0, *u)
    until(lambda: height() > 1.8, "flying again after the crash")
