"""A user's test with plain pymavlink: take off, lose a rotor, see the autopilot detect it.

Needs only ``pip install ftsitl`` (the ``sitl_vehicle`` fixture comes with it) and pytest.
Run: ``python -m pytest examples/test_pymavlink_rotor_loss.py`` (add ``-n 2`` with
pytest-xdist: each worker gets vehicles of its own).
"""
import os
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")       # MAVLink 2, before mavutil is imported
from pymavlink import mavutil  # noqa: E402

TIMEOUT_S = 30.0


def connect(vehicle):
    """A pymavlink connection on the vehicle's port, once its autopilot's heartbeat came."""
    m = mavutil.mavlink_connection(vehicle.mavlink_url, source_system=255, source_component=190)
    hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=TIMEOUT_S,
                      condition=f"HEARTBEAT.get_srcComponent() == {mavutil.mavlink.MAV_COMP_ID_AUTOPILOT1}")
    assert hb is not None, "no heartbeat from the autopilot"
    assert hb.get_srcSystem() == vehicle.sysid          # the fixture's vehicle, not another one
    return m


def command(m, vehicle, cmd, *params):
    """COMMAND_LONG to the autopilot; the COMMAND_ACK's result."""
    p = list(params) + [0.0] * (7 - len(params))
    m.mav.command_long_send(vehicle.sysid, 1, cmd, 0, *p)
    ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=5,
                       condition=f"COMMAND_ACK.command == {cmd}")
    assert ack is not None, f"no COMMAND_ACK for {cmd}"
    return ack.result


def wait_text(m, prefix):
    """The first STATUSTEXT starting with ``prefix`` within TIMEOUT_S."""
    end = time.monotonic() + TIMEOUT_S
    while time.monotonic() < end:
        st = m.recv_match(type="STATUSTEXT", blocking=True, timeout=1)
        if st is not None and st.text.startswith(prefix):
            return st
    raise AssertionError(f"no STATUSTEXT {prefix!r}")


# Paced at 4x real time: a socket the test leaves unread for a while (during wait_sim or
# inject_failure) holds seconds of telemetry, not the fraction of a second of an unpaced
# lockstep, so the FDD's STATUSTEXT is still there when the test reads (UDP drops the rest).
@pytest.mark.sitl(speed=4.0)
def test_takeoff_lose_rotor_2_and_the_fdd_names_it(sitl_vehicle):
    m = connect(sitl_vehicle)
    R = mavutil.mavlink
    assert command(m, sitl_vehicle, R.MAV_CMD_COMPONENT_ARM_DISARM, 1) == R.MAV_RESULT_ACCEPTED
    assert command(m, sitl_vehicle, R.MAV_CMD_NAV_TAKEOFF, *[float("nan")] * 6, 2.0) == R.MAV_RESULT_ACCEPTED
    up = m.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=TIMEOUT_S,
                      condition="LOCAL_POSITION_NED.z < -1.7")      # NED: 1.7 m up
    assert up is not None, "never climbed to 1.7 m"

    sitl_vehicle.inject_failure(rotor=2)                 # MAV_CMD_INJECT_FAILURE to the plant
    # the FDD says "FDD: rotor 2 lost ..." at the switch and "FDD: rotor 2 loss confirmed ..."
    # 10 ms later; UDP may drop the first while this socket is not read and the lockstep runs
    # as fast as it can, so either names the rotor
    st = wait_text(m, "FDD: rotor")
    assert st.text.startswith(("FDD: rotor 2 lost", "FDD: rotor 2 loss confirmed")), st.text
    assert st.severity == R.MAV_SEVERITY_CRITICAL
    assert sitl_vehicle.truth().height_m > 0.5           # the ground truth: still flying


@pytest.mark.sitl(airborne=2.5, params={"SIM_WIND_TURB": 0.02}, seed=3, speed=4.0)
def test_hovering_in_turbulence_lose_rotor_4(sitl_vehicle):
    m = connect(sitl_vehicle)
    sitl_vehicle.wait_sim(1.0)                           # one second of simulated hover
    sitl_vehicle.inject_failure(rotor=4)
    text = wait_text(m, "FDD: rotor").text
    assert text.startswith(("FDD: rotor 4 lost", "FDD: rotor 4 loss confirmed")), text
    t = sitl_vehicle.wait_sim(3.0)
    assert sitl_vehicle.truth().time_s >= t
    assert sitl_vehicle.truth().height_m > 0.5           # three rotors still hold it up
