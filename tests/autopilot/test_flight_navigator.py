"""The navigator's snapshot and the take-over of a vehicle found in the air by a restarted
autopilot (autopilot/flight/navigator.py, Autopilot.resume_airborne)."""
import json

import numpy as np
import pytest

from autopilot.flight.navigator import ItemKind, Mode, NavConfig, Navigator, NavItem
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


def _flying(cfg=None):
    nav = Navigator(cfg or NavConfig())
    nav.arm()
    nav.takeoff(2.0)
    nav.update(0.0, (0.0, 0.0, 2.0), (0, 0, 0))      # takeoff done: holding at 2 m
    return nav


def test_a_reposition_flies_there_and_holds_as_px4():
    nav = _flying()
    nav.reposition(3.0, 1.0, 2.5)
    assert nav.mode == Mode.HOLD and nav.target == (3.0, 1.0, 2.5)
    for k in range(1, 200):                           # 4 s without any setpoint: nothing happens
        out = nav.update(0.02 * k, (1.0, 0.5, 2.2), (0, 0, 0))
        assert not [e for e in out.events if e[0] == "failsafe"]
    assert nav.mode == Mode.HOLD and nav.target == (3.0, 1.0, 2.5)


def test_offboard_holds_where_it_is_when_the_setpoints_stop():
    nav = _flying(NavConfig(offboard_loss_t=1.0))
    nav.goto(4.0, 0.0, 2.0)
    t, events = 0.0, []
    for k in range(1, 60):                            # setpoints every 0.5 s up to 1 s: OFFBOARD goes on
        t = 0.02 * k
        if k % 25 == 0:
            nav.setpoint_heard()
        events += nav.update(t, (0.05 * k, 0.0, 2.0), (0, 0, 0)).events
    assert nav.mode == Mode.OFFBOARD and nav.target == (4.0, 0.0, 2.0) and events == [("mode", Mode.OFFBOARD)]
    lost_at = None
    for k in range(60, 200):                          # then none
        t = 0.02 * k
        out = nav.update(t, (min(0.05 * k, 4.0), 0.0, 2.0), (0, 0, 0))
        if out.events:
            lost_at, where = t, (min(0.05 * k, 4.0), 0.0, 2.0)
            assert out.events == [("failsafe", "offboard setpoints lost", Mode.HOLD), ("mode", Mode.HOLD)]
            break
    assert lost_at is not None and 1.0 < lost_at - 50 * 0.02 <= 1.0 + 0.03   # the last setpoint at t = 1.0 s
    assert nav.mode == Mode.HOLD and nav.target == where


@pytest.mark.parametrize("obl_rc_act, mode", [(0, Mode.HOLD), (5, Mode.HOLD), (3, Mode.RTL), (4, Mode.LAND)])
def test_the_offboard_loss_action_is_com_obl_rc_act(obl_rc_act, mode):
    store = ParamStore()
    store.set("COM_OBL_RC_ACT", obl_rc_act, save=False)
    store.set("COM_OF_LOSS_T", 0.5, save=False)
    nav = Navigator(Autopilot(store)._nav_config())
    nav.arm()
    nav.takeoff(2.0)
    nav.update(0.0, (0.0, 0.0, 2.0), (0, 0, 0))
    nav.goto(3.0, 3.0, 2.0)
    for k in range(1, 40):
        nav.update(0.02 * k, (2.0, 2.0, 2.0), (0, 0, 0))     # away from home: a return flies first
    assert nav.mode == mode
    with pytest.raises(Exception):
        store.set("COM_OBL_RC_ACT", 6, save=False)     # terminate / disarm are not offered
