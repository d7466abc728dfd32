"""open_link (groundstation/link/open.py) against scripted vehicles on loopback: the heartbeat is
asked for once when the vehicle's telemetry comes first, a vehicle that does not answer is
heard at its own next heartbeat, and a listening URL still names every vehicle that
heartbeats within one period of the opening."""
from __future__ import annotations

import time

import pytest
from fake_vehicle import FakeVehicle, mavlink2

from groundstation.harness.sitl import free_udp_port
from groundstation.link import LinkError, LinkTimeout
from groundstation.link.open import open_link

REQUEST = mavlink2.MAV_CMD_REQUEST_MESSAGE
ANSWERS = {REQUEST: (mavlink2.MAV_RESULT_ACCEPTED, None)}


def _requests(vehicle):
    return [m for m in vehicle.commands if m.command == REQUEST]


def _started(vehicle):
    """``vehicle`` running, its first heartbeat sent (before any link listens: lost)."""
    vehicle.start()
    end = time.monotonic() + 5.0
    while vehicle.heartbeats_sent < 1 and time.monotonic() < end:
        time.sleep(0.005)
    assert vehicle.heartbeats_sent >= 1
    return vehicle


def test_a_vehicle_streaming_telemetry_is_asked_for_its_heartbeat_once():
    port = free_udp_port()
    # its first heartbeat goes out before the link listens, the next one 30 s later
    v = _started(FakeVehicle(port, answers=ANSWERS, hb_period=30.0, attitude=True, sysid=4))
    try:
        with open_link(f"udpin:127.0.0.1:{port}", timeout=3.0) as link:
            assert link.target_system == 4 and link.heartbeat_of() is not None
        asked = _requests(v)
        assert len(asked) == 1 and asked[0].param1 == mavlink2.MAVLINK_MSG_ID_HEARTBEAT
        assert (asked[0].target_system, asked[0].target_component) == (4, 1)
    finally:
        v.close()


def test_a_vehicle_that_refuses_the_request_is_heard_at_its_next_heartbeat():
    port = free_udp_port()
    v = _started(FakeVehicle(port, hb_period=0.5, attitude=True))   # UNSUPPORTED, no heartbeat sent
    try:
        with open_link(f"udpin:127.0.0.1:{port}", timeout=3.0) as link:
            assert link.target_system == 1
        assert len(_requests(v)) == 1                              # asked once, not again
    finally:
        v.close()


def test_no_request_when_the_heartbeat_comes_first():
    v = FakeVehicle(answers=ANSWERS, hb_period=0.05)              # heartbeats only, to whoever talks
    v.start()
    try:
        with open_link(f"udpout:127.0.0.1:{v.port}", timeout=3.0) as link:
            assert link.target_system == 1
        assert _requests(v) == []
    finally:
        v.close()


def test_a_listening_url_still_names_a_second_vehicle_heard_only_by_its_heartbeat():
    port = free_udp_port()
    fast = _started(FakeVehicle(port, answers=ANSWERS, hb_period=30.0, attitude=True, sysid=2))
    slow = _started(FakeVehicle(port, hb_period=0.6, sysid=3))    # no telemetry, no answer
    try:
        with pytest.raises(LinkError, match="2 vehicles at udpin:127.0.0.1:.*: 2, 3; say which"):
            open_link(f"udpin:127.0.0.1:{port}", timeout=3.0)
        with open_link(f"udpin:127.0.0.1:{port}", timeout=3.0, sysid=2) as link:
            assert link.target_system == 2
        assert [m.target_system for m in _requests(fast)] == [2, 2]   # once per opening
        assert _requests(slow) == []                               # never asked: another vehicle's id
    finally:
        fast.close()
        slow.close()


def test_no_vehicle_is_a_timeout_naming_the_url():
    url = f"udpin:127.0.0.1:{free_udp_port()}"
    with pytest.raises(LinkTimeout, match=f"no heartbeat from {url} within 0.3 s"):
        open_link(url, timeout=0.3)
