"""The autopilot as one object (autopilot/vehicle.py): the navigator's rate against the
inner loop, pre-arm checks, arming both layers, the FDD report, state for telemetry."""
import math

import numpy as np
import pytest

from autopilot.core import T_LOE
from autopilot.core import layout as L
from autopilot.estimation import fdd as fddm
from autopilot.flight.navigator import CommandDenied, Mode
from autopilot.params import ParamStore
from autopilot.vehicle import NAV_DIVIDER, Autopilot

W_HOVER = 197.9


def meas(z=0.0, roll=0.0, w=0.0):
    m = np.zeros(16)
    m[2] = z
    m[6] = roll
    m[12:16] = w
    return m


def test_the_navigator_runs_every_nav_divider_ticks_and_acts_from_the_next():
    ap = Autopilot(ParamStore())
    ap.start_airborne(0.0, 0.0, 2.0)
    ap.goto(3.0, 1.0, 2.0)
    tgt = lambda: tuple(ap.core.st[L.S_TGT:L.S_TGT_END])   # noqa: E731
    for _ in range(NAV_DIVIDER - 1):
        ap.step(meas(2.0, w=W_HOVER))
    assert tgt() == (0.0, 0.0, 2.0) and ap.tick == NAV_DIVIDER - 1
    ap.step(meas(2.0, w=W_HOVER))                  # the NAV_DIVIDER-th tick runs the navigator
    assert tgt() == (3.0, 1.0, 2.0)
    assert ap.time == pytest.approx(NAV_DIVIDER / 500.0)


def test_ticks_run_elsewhere_are_counted_and_the_navigator_runs_once_at_a_boundary():
    ap = Autopilot(ParamStore())
    ap.start_airborne(0.0, 0.0, 2.0)
    ap.goto(1.0, 0.0, 2.0)
    ap.ticks_done(NAV_DIVIDER - 2, meas(2.0))
    assert tuple(ap.core.st[L.S_TGT:L.S_TGT_END]) == (0.0, 0.0, 2.0)
    ap.ticks_done(3 * NAV_DIVIDER, meas(2.0))      # crosses several boundaries: runs once, with this one
    assert tuple(ap.core.st[L.S_TGT:L.S_TGT_END]) == (1.0, 0.0, 2.0)
    assert ap.tick == 4 * NAV_DIVIDER - 2
    np.testing.assert_array_equal(ap._last_meas, meas(2.0))


@pytest.mark.parametrize("m,why", [(None, "no sensor data yet"), (meas(0.0) * np.nan, "not finite"),
                                   (meas(1.0), "not on the ground"), (meas(0.0, roll=0.6), "tilted 34 deg")])
def test_prearm_checks_refuse_and_say_why(m, why):
    ap = Autopilot(ParamStore())
    if m is not None:
        ap.step(m)
    ok, reason = ap.prearm_check()
    assert not ok and why in reason
    with pytest.raises(CommandDenied, match=why.split()[0]):
        ap.arm()
    assert not ap.armed


def test_arm_and_disarm_act_on_both_layers():
    ap = Autopilot(ParamStore())
    ap.step(meas(0.0, roll=math.radians(10)))       # a small tilt is fine
    assert ap.prearm_check() == (True, "")
    ap.arm()
    assert ap.armed and ap.core.armed and ap.mode == Mode.HOLD
    ap.disarm()
    assert not ap.armed and not ap.core.armed


def test_a_lost_rotor_refuses_arming():
    ap = Autopilot(ParamStore())
    ap.step(meas(0.0))
    ap.core.st[L.S_LOST] = 4
    ok, reason = ap.prearm_check()
    assert not ok and reason == "rotor 4 lost: reboot the vehicle first"


def test_a_reboot_clears_the_latched_loss_and_a_crash_stays_until_the_plant_says():
    """After a loss the vehicle cannot arm until a reboot (PX4 behaves so too); a crash
    refuses arming with the reason, and the autopilot's reboot does not clear it (the node
    clears it when the simulator starts again)."""
    ap = Autopilot(ParamStore())
    ap.step(meas(0.0))
    ap.core.st[L.S_LOST] = 2
    assert not ap.prearm_check()[0]
    old_core = ap.core
    ap.reboot()
    assert ap.core is not old_core and ap.lost_rotor == 0 and not ap.armed
    assert ap.pop_events() == [("rebooted",)]
    ap.step(meas(0.0))
    assert ap.prearm_check() == (True, "")
    ap.start_airborne(0.0, 0.0, 2.0)
    ap.on_crash("the plant reports a crash")
    assert not ap.armed and not ap.core.armed                   # motors off
    ok, reason = ap.prearm_check()
    assert not ok and reason == "crashed (the plant reports a crash): reboot the vehicle first"
    ap.reboot()
    assert not ap.prearm_check()[0]


def test_start_airborne_holds_armed_in_the_air():
    ap = Autopilot(ParamStore())
    ap.start_airborne(1.0, 2.0, 3.0)
    assert ap.armed and ap.core.armed and ap.mode == Mode.HOLD and not ap.nav.landed
    assert ap.core.st[L.S_INAIR] == 1.0 and tuple(ap.core.st[L.S_TGT:L.S_TGT_END]) == (1.0, 2.0, 3.0)


def _fdd_switch(ap, rotor, mode):
    """The kernel's FDD as fdd_step leaves it at a switch to the FT law for ``rotor``."""
    f = ap.core.fdd
    f[fddm.F_LOST] = rotor; f[fddm.F_CAND] = rotor; f[fddm.F_ROTOR] = rotor
    f[fddm.F_NSW] += 1; f[fddm.F_MODE] = mode
    if mode == fddm.CONFIRMED:
        f[fddm.F_NCONF] += 1; f[fddm.F_TCONF] = ap.core.time


def test_the_fdd_decision_is_reported_once_with_its_switch_time():
    ap = Autopilot(ParamStore())
    ap.start_airborne(0.0, 0.0, 2.5)
    for _ in range(3 * NAV_DIVIDER):
        ap.step(meas(2.5, w=W_HOVER))
    assert ap.lost_rotor == 0 and ap.fdd_switch_time is None and ap.pop_events() == []
    _fdd_switch(ap, 2, fddm.CONFIRMED)            # the kernel's FDD decides on the next tick
    t_switch = ap.core.time
    for _ in range(2 * NAV_DIVIDER):
        ap.step(meas(2.5, w=W_HOVER))
    ev = ap.pop_events()
    assert ev.count(("fdd", 2, t_switch)) == 1 and ("rotor_lost", 2) in ev
    assert [e[:3] for e in ev if e[0] == "fdd_confirmed"] == [("fdd_confirmed", 2, t_switch)]
    assert ap.lost_rotor == 2 and ap.fdd_switch_time == t_switch
    assert ap.fdd_status["state"] == fddm.CONFIRMED and ap.fdd_status["reverts"] == 0
    for _ in range(2 * NAV_DIVIDER):
        ap.step(meas(2.5, w=W_HOVER))
    assert not any(e[0].startswith("fdd") for e in ap.pop_events())


def test_an_unconfirmed_switch_is_reverted_and_reported_and_the_vehicle_flies_on():
    """A switch on a healthy hovering vehicle: the data after it show no loss, so the FDD goes
    back to the fault-free law within FDD_CONF_T; the navigator never hears of a lost rotor."""
    ap = Autopilot(ParamStore())
    ap.start_airborne(0.0, 0.0, 2.5)
    for _ in range(3 * NAV_DIVIDER):
        ap.step(meas(2.5, w=W_HOVER))
    ap.pop_events()
    _fdd_switch(ap, 3, fddm.PENDING)
    t_switch = ap.core.time
    ap.step(meas(2.5, w=W_HOVER))
    assert ap.lost_rotor == 3
    for _ in range(2 * NAV_DIVIDER):
        ap.step(meas(2.5, w=W_HOVER))
    ev = ap.pop_events()
    assert ("fdd", 3, t_switch) in ev and ("rotor_lost", 3) not in ev
    rev = [e for e in ev if e[0] == "fdd_reverted"]
    assert len(rev) == 1 and rev[0][1] == 3
    assert t_switch < rev[0][2] <= t_switch + ap.params.get("FDD_CONF_T") + 1e-9
    assert ap.lost_rotor == 0 and ap.fdd_status["reverts"] == 1 and ap.fdd_status["state"] == fddm.MONITOR
    w = ap.step(meas(2.5, w=W_HOVER))
    assert np.all(w > 0.5 * W_HOVER)                        # all four rotors fly again


def test_loss_of_effectiveness_is_a_copy():
    ap = Autopilot(ParamStore())
    ap.core.tel[T_LOE:T_LOE + 4] = (0.1, 0.2, 0.9, 0.0)
    loe = ap.loss_of_effectiveness
    np.testing.assert_array_equal(loe, [0.1, 0.2, 0.9, 0.0])
    loe[:] = 5.0
    assert ap.core.tel[T_LOE + 2] == 0.9


def test_refresh_params_reaches_both_layers():
    store = ParamStore()
    ap = Autopilot(store)
    kal0 = ap.core.kal.copy()
    store.set("MIS_TAKEOFF_ALT", 4.0, save=False)
    store.set("FDD_RW", 2.0 * store.get("FDD_RW"), save=False)
    ap.refresh_params()
    assert ap.nav.cfg.takeoff_alt == 4.0
    assert not np.allclose(ap.core.kal, kal0)
