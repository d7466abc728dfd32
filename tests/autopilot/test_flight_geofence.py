"""Position limits and PX4's simple geofence (autopilot/flight/geofence.py), and the fence
acting on a flying vehicle (autopilot/vehicle.py)."""
import math

import numpy as np
import pytest

from autopilot.flight.geofence import (GF_HOLD, GF_LAND, GF_RETURN, GF_TERMINATE, GF_WARN, Geofence,
                                       PositionLimits, global_position_error)
from autopilot.flight.navigator import Mode
from autopilot.params import ParamStore
from autopilot.vehicle import NAV_DIVIDER, Autopilot


def test_one_set_of_limits():
    lim = PositionLimits(alt_max=100.0)
    assert lim.check(3.0, -4.0, 2.5) is None and lim.top == 100.0
    assert "under the ground" in lim.check(0.0, 0.0, -50.0)
    assert "over the 100 m limit" in lim.check(0.0, 0.0, 3.4e38)
    assert "not finite" in lim.check(math.nan, 0.0, 2.0) and "not finite" in lim.check(0.0, math.inf, 2.0)
    fenced = PositionLimits(alt_max=100.0, fence_hor=10.0, fence_ver=20.0)
    assert fenced.top == 20.0 and "over the 20 m" in fenced.check(0.0, 0.0, 25.0)
    assert "beyond the 10 m geofence" in fenced.check(8.0, 7.0, 5.0) and fenced.check(6.0, 7.0, 5.0) is None
    assert PositionLimits.from_params(ParamStore().get) == PositionLimits(100.0, 0.0, 0.0)


def test_latitude_and_longitude_must_be_places():
    assert global_position_error(47.4, 8.5) is None
    assert "longitude 214" in global_position_error(47.4, 214.0)
    assert "latitude" in global_position_error(-91.0, 0.0)
    assert "latitude" in global_position_error(math.nan, 0.0)


def test_a_breach_is_reported_once_while_flying_and_rearmed_inside():
    f = Geofence(hor_max=5.0, ver_max=10.0, action=GF_RETURN)
    assert f.check((6.0, 0.0, 2.0), flying=False) is None           # on the ground: no breach
    b = f.check((6.0, 0.0, 2.0), flying=True)
    assert b.action == GF_RETURN and "beyond 5 m" in b.text and "return" in b.text
    assert f.check((7.0, 0.0, 2.0), flying=True) is None            # still the same breach
    assert f.check((1.0, 0.0, 2.0), flying=True) is None            # back inside: re-armed
    assert "over 10 m" in f.check((1.0, 0.0, 11.0), flying=True).text
    assert Geofence().check((1e9, 0.0, 1e9), flying=True) is None    # both limits 0: no fence


def _flying(**params):
    store = ParamStore()
    for k, v in params.items():
        store.set(k, v, save=False)
    ap = Autopilot(store)
    ap.start_airborne(0.0, 0.0, 3.0)
    return ap


def _at(ap, x, y, z):
    meas = np.zeros(16)
    meas[0:3] = (x, y, z)
    ap.ticks_done(NAV_DIVIDER, meas)          # one navigator step at that position
    ap.ticks_done(NAV_DIVIDER, meas)          # and the next one applies its failsafe
    return [e for e in ap.pop_events() if e[0] in ("geofence", "failsafe")]


@pytest.mark.parametrize("action, mode", [(GF_HOLD, Mode.HOLD), (GF_RETURN, Mode.RTL), (GF_LAND, Mode.LAND)])
def test_the_fence_takes_its_action(action, mode):
    ap = _flying(GF_MAX_HOR_DIST=5.0, GF_ACTION=action)
    ap.goto(20.0, 0.0, 3.0)
    assert _at(ap, 2.0, 0.0, 3.0) == [] and ap.mode == Mode.OFFBOARD
    events = _at(ap, 6.0, 0.0, 3.0)
    assert events[0][0] == "geofence" and ("failsafe", "geofence", mode) in events and ap.mode == mode


def test_warning_only_and_terminate():
    ap = _flying(GF_MAX_VER_DIST=4.0, GF_ACTION=GF_WARN)
    ap.goto(0.0, 0.0, 8.0)
    assert [e[0] for e in _at(ap, 0.0, 0.0, 5.0)] == ["geofence"] and ap.mode == Mode.OFFBOARD
    ap = _flying(GF_MAX_VER_DIST=4.0, GF_ACTION=GF_TERMINATE)
    _at(ap, 0.0, 0.0, 5.0)
    assert not ap.armed and not ap.core.armed
