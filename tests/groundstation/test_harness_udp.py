"""The UDP scenario runner's ground station and mission, without the real processes (the
flights themselves: tests/integration/test_link_equality.py): bounded waits that end when a
process exits, refusals at once, the plant's hold, the mission items."""
from __future__ import annotations

import subprocess
import sys

import pytest
from fake_vehicle import FakeVehicle

from groundstation.harness.scenario.spec import parse_scenario
from groundstation.harness.scenario.udp import UdpRunError, _Ground, mission_upload_items
from groundstation.link import CommandDenied, CommandResult, LinkTimeout, mavlink2


class Running:
    """A process that has not exited."""

    returncode = None

    def poll(self):
        return None


@pytest.fixture
def dead():
    p = subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"])
    p.wait(timeout=30)
    return p


def _ground(procs, timeout=5.0):
    return _Ground(procs, timeout)


def test_an_exchange_is_tried_again_while_it_times_out():
    g = _ground({"plant": Running()})
    tries = []

    def attempt():
        tries.append(1)
        if len(tries) < 3:
            raise LinkTimeout("nothing yet")
        return "done"
    try:
        assert g.exchange(attempt, "x") == "done" and len(tries) == 3
    finally:
        g.link.close()


def test_a_dead_process_ends_the_wait_at_once_naming_it(dead):
    g = _ground({"plant": Running(), "autopilot": dead})
    tries = []

    def attempt():
        tries.append(1)
        raise LinkTimeout("nothing")
    try:
        with pytest.raises(UdpRunError, match=r"^autopilot exited \(code 3\) while waiting for arm$"):
            g.exchange(attempt, "arm")
        with pytest.raises(UdpRunError, match="autopilot exited"):
            g.until(lambda: False, "the plant to hold at tick 5")
    finally:
        g.link.close()
    assert len(tries) == 1


def test_a_refusal_is_not_tried_again():
    g = _ground({"plant": Running()})
    tries = []

    def attempt():
        tries.append(1)
        raise CommandDenied("DO_SET_MODE (176) denied by 1/1: not armed", CommandResult(176, 2, 1, 0.1))
    try:
        with pytest.raises(UdpRunError, match=r"^start mission: DO_SET_MODE \(176\) denied by 1/1: not "):
            g.exchange(attempt, "start mission")
    finally:
        g.link.close()
    assert len(tries) == 1


def test_a_wait_that_never_ends_times_out():
    g = _ground({"plant": Running()}, timeout=0.2)
    try:
        with pytest.raises(UdpRunError, match="timed out after 0.2 s waiting for the autopilot's HEARTBEAT"):
            g.until(lambda: False, "the autopilot's HEARTBEAT")
    finally:
        g.link.close()


def test_the_hold_is_set_through_the_autopilot_and_awaited():
    g = _ground({"plant": Running()})
    vehicle = FakeVehicle(gcs_port=g.port)    # the autopilot: it routes the plant component's messages
    vehicle.start()
    try:
        g.until(lambda: g.link.heartbeat_of() is not None, "the autopilot's HEARTBEAT")
        g.hold_at(7)
        assert g.held == 7 and vehicle.plant_params["SIM_HOLD_TICK"] == 7.0
        g.hold_at(1500)
        assert g.held == 1500
    finally:
        g.link.close()
        vehicle.close()


def test_mission_items_in_the_order_of_the_in_process_runner():
    sc = parse_scenario({"name": "m", "duration": 3.0,
                         "initial": {"position": [0.0, 0.0, 2.5], "airborne": True},
                         "waypoints": [{"position": [1.0, 0.5, 2.5], "speed": 1.5},
                                       {"position": [2.0, -1.0, 3.0], "hold": 0.5}]})
    items = mission_upload_items(sc)
    assert [i.command for i in items] == [mavlink2.MAV_CMD_DO_CHANGE_SPEED, mavlink2.MAV_CMD_NAV_WAYPOINT,
                                          mavlink2.MAV_CMD_NAV_LOITER_TIME]
    assert [i.seq for i in items] == [0, 1, 2] and items[0].param2 == 1.5
    assert {i.frame for i in items[1:]} == {mavlink2.MAV_FRAME_LOCAL_NED}
    assert (items[1].x, items[1].y, items[1].z) == (1.0, -0.5, -2.5)           # paper z-up -> NED
    assert (items[2].x, items[2].y, items[2].z, items[2].param1) == (2.0, 1.0, -3.0, 0.5)
