"""The navigator's snapshot and the take-over of a vehicle found in the air by a restarted
autopilot (autopilot/flight/navigator.py, Autopilot.resume_airborne)."""
import json

import numpy as np
import pytest

from autopilot.flight.navigator import ItemKind, Mode, NavItem, Navigator
from autopilot.params import ParamStore
from autopilot.vehicle import Autopilot

MISSION = [NavItem(0, ItemKind.TAKEOFF, z=2.5), NavItem(1, ItemKind.WAYPOINT, 3.0, 0.0, 2.5),
           NavItem(2, ItemKind.WAYPOINT, 3.0, 3.0, 2.5), NavItem(3, ItemKind.LAND)]


def _flying_mission(current):
    nav = Navigator()
    nav.set_mission(MISSION)
    nav.pos = (0.0, 0.0, 0.0)
    nav.arm()
    nav.start_mission()
    nav.current = current
    nav._start_item()
    return nav


def test_a_restarted_navigator_goes_on_with_the_saved_mission_item():
    saved = json.loads(json.dumps(_flying_mission(2).snapshot()))   # through the file's JSON
    assert saved["mode"] == "AUTO.MISSION" and saved["current"] == 2 and saved["armed"]
    nav = Navigator()
    nav.set_mission(MISSION)
    nav.resume((2.9, 1.0, 2.4), saved)
    assert nav.armed and not nav.landed and nav.mode == Mode.MISSION and nav.current == 2
    assert nav.target == (3.0, 3.0, 2.5)
    assert ("resumed", Mode.MISSION) in nav.update(0.0, (2.9, 1.0, 2.4), (0, 0, 0)).events


@pytest.mark.parametrize("saved, mode, target", [
    (None, Mode.HOLD, (1.0, 2.0, 3.0)),                                            # nothing saved
    ({"armed": False, "mode": "AUTO.MISSION", "current": 1}, Mode.HOLD, (1.0, 2.0, 3.0)),   # was disarmed
    ({"armed": True, "mode": "AUTO.RTL"}, Mode.RTL, None),
    ({"armed": True, "mode": "AUTO.LAND"}, Mode.LAND, None),
    ({"armed": True, "mode": "OFFBOARD", "target": [4.0, 0.0, 5.0]}, Mode.OFFBOARD, (4.0, 0.0, 5.0)),
    ({"armed": True, "mode": "AUTO.TAKEOFF", "target": [0.0, 0.0, 6.0]}, Mode.TAKEOFF, (1.0, 2.0, 6.0)),
    ({"armed": True, "mode": "AUTO.MISSION", "current": 9}, Mode.HOLD, (1.0, 2.0, 3.0)),      # no such item
    ({"armed": True, "mode": "OFFBOARD", "target": [float("nan"), 0, 1]}, Mode.HOLD, (1.0, 2.0, 3.0)),
    ({"armed": True, "mode": "no such mode"}, Mode.HOLD, (1.0, 2.0, 3.0)),
])
def test_what_a_restarted_navigator_does_with_what_was_saved(saved, mode, target):
    nav = Navigator()
    nav.set_mission(MISSION)
    nav.resume((1.0, 2.0, 3.0), saved)
    assert nav.armed and nav.mode == mode
    if target is not None:
        assert nav.target == target


def test_the_autopilot_takes_over_armed_at_the_measured_position():
    ap = Autopilot(ParamStore())
    ap.set_mission(MISSION)
    meas = np.zeros(16)
    meas[0:3] = (2.0, 1.0, 2.4)
    ap.resume_airborne(meas, {"armed": True, "mode": "AUTO.MISSION", "current": 1})
    assert ap.armed and ap.core.armed and ap.mode == Mode.MISSION and ap.nav.target == (3.0, 0.0, 2.5)
    w = ap.step(meas)
    idle = Autopilot(ParamStore()).step(meas)              # one that did not take over
    assert np.all(np.isfinite(w)) and w.sum() > 100.0 and not idle.any()
