"""The navigator (autopilot/flight/navigator.py): modes, missions, landing detection, the
rotor-loss action and the failsafes, as a pure state machine (time and state passed in)."""
import math

import pytest

from autopilot.flight.navigator import CommandDenied, ItemKind, Mode, NavConfig, Navigator, NavItem

NAN = float("nan")
STILL = (0.0, 0.0, 0.0)


def airborne(z=2.0, **cfg):
    nav = Navigator(NavConfig(**cfg))
    nav.arm()
    nav.takeoff(z)
    nav.update(0.0, (0.0, 0.0, z), STILL)          # reached: HOLD
    return nav


def test_arming_checks_and_the_ground_target():
    nav = Navigator()
    with pytest.raises(CommandDenied, match="tilted"):
        nav.arm(False, "tilted 40 deg")
    assert not nav.armed
    nav.pos = (1.0, -2.0, 0.02)
    nav.arm()
    assert nav.armed and nav.landed and nav.mode == Mode.HOLD and nav.target == (1.0, -2.0, 0.0)
    nav.arm()                                        # armed already: nothing new
    assert nav.update(0.0, nav.pos, STILL).events == [("armed",)]


def test_commands_need_arming_and_sane_values():
    nav = Navigator()
    for cmd in (lambda: nav.takeoff(2.0), nav.hold, nav.land, nav.rtl, lambda: nav.goto(1.0, 0.0, 2.0),
                nav.start_mission):
        with pytest.raises(CommandDenied):
            cmd()
    nav.arm()
    with pytest.raises(CommandDenied, match="out of range"):
        nav.takeoff(0.1)
    with pytest.raises(CommandDenied, match="not finite"):
        nav.goto(NAN, 0.0, 2.0)
    with pytest.raises(CommandDenied, match="speed"):
        nav.set_speed(-1.0)
    with pytest.raises(CommandDenied, match="no mission"):
        nav.start_mission()
    with pytest.raises(CommandDenied, match="no mission item"):
        nav.set_current(3)
    assert nav.mode == Mode.HOLD and nav.target == (0.0, 0.0, 0.0)     # nothing was changed


def test_takeoff_to_the_default_altitude_then_hold():
    nav = Navigator(NavConfig(takeoff_alt=3.0, acceptance_radius=0.3))
    nav.arm()
    nav.takeoff(NAN)                                  # MAVLink "no value": MIS_TAKEOFF_ALT
    assert nav.mode == Mode.TAKEOFF and nav.target == (0.0, 0.0, 3.0) and not nav.landed
    out = nav.update(1.0, (0.0, 0.0, 2.5), STILL)
    assert nav.mode == Mode.TAKEOFF and out.target == (0.0, 0.0, 3.0) and out.armed
    out = nav.update(2.0, (0.0, 0.0, 2.8), STILL)
    assert nav.mode == Mode.HOLD and ("takeoff_done",) in out.events


def test_disarm_in_the_air_needs_force():
    nav = airborne()
    with pytest.raises(CommandDenied, match="land first"):
        nav.disarm()
    assert nav.armed
    nav.disarm(force=True)
    assert not nav.armed


def test_mission_items_in_order_with_speed_loiter_and_here():
    nav = airborne(z=2.0, acceptance_radius=0.3)
    nav.set_mission([NavItem(0, ItemKind.SPEED, value=1.5), NavItem(1, ItemKind.WAYPOINT, 4.0, 0.0, 2.0),
                     NavItem(2, ItemKind.LOITER_TIME, NAN, NAN, 3.0, value=2.0),
                     NavItem(3, ItemKind.WAYPOINT, 0.0, 0.0, 2.0)])
    nav.start_mission()
    assert nav.mode == Mode.MISSION and nav.speed_xy == 1.5      # the speed item acts at once
    assert nav.target == (4.0, 0.0, 2.0)
    out = nav.update(1.0, (2.0, 0.0, 2.0), STILL)
    assert nav.current == 1 and out.target == (4.0, 0.0, 2.0) and out.speed_xy == 1.5
    out = nav.update(2.0, (3.9, 0.0, 2.0), STILL)                # within the acceptance radius
    assert ("item_reached", 1) in out.events and ("current", 2) in out.events
    assert nav.target == (3.9, 0.0, 3.0)                         # NaN x, y: where it is
    nav.update(3.0, (3.9, 0.0, 2.95), STILL)                     # arrived: the loiter starts
    nav.update(4.9, (3.9, 0.0, 3.0), STILL)
    assert nav.current == 2                                      # 1.9 s of 2
    out = nav.update(5.0, (3.9, 0.0, 3.0), STILL)
    assert ("item_reached", 2) in out.events and nav.target == (0.0, 0.0, 2.0)
    out = nav.update(9.0, (0.1, 0.0, 2.0), STILL)
    assert ("mission_finished",) in out.events and nav.mission_finished
    assert nav.mode == Mode.HOLD and nav.target == (0.1, 0.0, 2.0)
    nav.start_mission()                                          # a finished mission starts over
    assert nav.current == 1 and nav.mode == Mode.MISSION


def test_landing_is_detected_after_a_second_still_on_the_ground():
    nav = airborne(land_speed=0.7)
    nav.land()
    out = nav.update(0.0, (0.5, 0.2, 1.0), (0.0, 0.0, -0.7))
    assert out.target == (0.0, 0.0, -2.0) and out.speed_z == 0.7       # sink at LND_SPEED, keep x, y
    nav.update(1.0, (0.5, 0.2, 0.05), (0.0, 0.0, -0.1))
    out = nav.update(1.5, (0.5, 0.2, 0.05), (0.0, 0.0, 0.3))             # a bounce restarts the wait
    assert nav.armed
    nav.update(2.0, (0.5, 0.2, 0.05), STILL)
    assert nav.armed and nav.update(3.0, (0.5, 0.2, 0.05), STILL).armed  # exactly 1 s: not yet
    out = nav.update(3.1, (0.5, 0.2, 0.05), STILL)
    assert not out.armed and nav.landed
    assert ("landed",) in out.events and ("disarmed",) in out.events


def test_a_land_item_finishes_the_mission_at_touchdown():
    nav = airborne()
    nav.set_mission([NavItem(0, ItemKind.WAYPOINT, 1.0, 0.0, 2.0), NavItem(1, ItemKind.LAND)])
    nav.start_mission()
    nav.update(0.0, (1.0, 0.0, 2.0), STILL)
    out = nav.update(0.1, (1.0, 0.0, 2.0), STILL)
    assert nav.mode == Mode.LAND and ("mode", Mode.LAND) in out.events
    nav.update(1.0, (1.0, 0.0, 0.02), STILL)
    out = nav.update(2.5, (1.0, 0.0, 0.02), STILL)
    assert ("item_reached", 1) in out.events and ("mission_finished",) in out.events
    assert nav.mission_finished and not nav.armed


def test_return_keeps_the_highest_altitude_then_lands_at_home():
    nav = airborne(z=2.0, acceptance_radius=0.3)
    nav.goto(6.0, 8.0, 4.0)
    nav.update(0.0, (6.0, 8.0, 4.0), STILL)
    nav.rtl()
    out = nav.update(1.0, (6.0, 8.0, 4.0), STILL)
    assert nav.mode == Mode.RTL and out.target == (0.0, 0.0, 4.0)
    out = nav.update(2.0, (3.0, 4.0, 3.5), STILL)                  # the altitude is kept, not re-picked
    assert out.target == (0.0, 0.0, 4.0)
    out = nav.update(3.0, (0.1, -0.1, 4.0), STILL)
    assert nav.mode == Mode.LAND and ("mode", Mode.LAND) in out.events


@pytest.mark.parametrize("action,mode", [(0, Mode.MISSION), (1, Mode.HOLD), (2, Mode.LAND)])
def test_rotor_loss_action_once(action, mode):
    nav = airborne(ft_action=action)
    nav.set_mission([NavItem(0, ItemKind.WAYPOINT, 10.0, 0.0, 2.0)])
    nav.start_mission()
    out = nav.update(1.0, (1.0, 0.0, 2.0), STILL, lost_rotor=2)
    assert ("rotor_lost", 2) in out.events and nav.mode == mode
    if action == 1:
        assert out.target == (1.0, 0.0, 2.0)                       # holds where it was
    out = nav.update(1.02, (1.1, 0.0, 2.0), STILL, lost_rotor=2)
    assert not any(e[0] == "rotor_lost" for e in out.events)      # reported once


def test_navigator_failsafe_actions():
    for action, mode in ((0, Mode.HOLD), (1, Mode.HOLD), (2, Mode.RTL), (3, Mode.LAND)):
        nav = Navigator()
        nav.arm()
        nav.takeoff(2.0)
        nav.update(0.0, (3, 0, 2.0), (0, 0, 0))
        nav.failsafe(action, "data link lost")
        ev = nav.update(0.02, (3, 0, 2.0), (0, 0, 0)).events
        assert nav.mode == mode
        assert ("failsafe", "data link lost", None if action == 0 else mode) in ev
    ground = Navigator()
    ground.arm()
    ground.failsafe(3, "data link lost")                # on the ground: nothing to do
    assert ground.mode == Mode.HOLD and ground.armed


def test_speed_commands():
    nav = airborne()
    nav.set_speed(2.5)
    assert nav.update(0.0, (0.0, 0.0, 2.0), STILL).speed_xy == 2.5
    nav.default_speed()
    assert nav.update(0.1, (0.0, 0.0, 2.0), STILL).speed_xy == 0.0      # the parameter's limit
    assert math.isclose(nav.update(0.2, (0.0, 0.0, 2.0), STILL).speed_z, 0.0)
