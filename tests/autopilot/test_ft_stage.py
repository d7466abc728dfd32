"""The fault-tolerant stage (laws/ft_stage.py ft_step): the NTSMC's spin-up handed over to the
linear law (FT_NT_UNTIL, FT_NT_LIN_DT), the integral sliding mode restarted where the linear law
takes over, the rate guard on the actuated axis, the linear law's unactuated-axis gains
faded in with the measured spin (FT_K_FADE), its design drag (FT_KR_EST, FT_KR_T) and its spin-up
scheduled on the predicted spin (FT_R_AHEAD, laws/fault_tolerant.py spin_ahead), and the outer
loop's limits of each law (FT_ACC_MAX, FT_TILT_MAX; FT_NT_ACC_MAX, FT_NT_TILT_MAX) and the spin-up's
(FT_SU_T, FT_SU_TILT, FT_SU_ACC), its collective (FT_SU_AZ) and its wobble (FT_WOB_A, FT_WOB_F)."""
import math

import numpy as np
import pytest

from autopilot import params as pp
from autopilot.laws.fault_tolerant import (FT_INNER_WORK_N, K_CACHE_N, rate_guard, slow_spin_up_ratio,
                                           spin_ahead)
from autopilot.laws.ft_ism import ISM_N
from autopilot.laws.ft_ntsmc import NTSMC_TEL_N, NTSMC_WORK_N
from autopilot.laws.ft_rotation import ROT_N
from autopilot.laws.ft_stage import ft_step, pair_torque_share, spin_up_wobble

DT = 0.002


def prm(**kw):
    ps = pp.ParamStore()
    ps.update(kw)
    return ps.pack()


def step(p, t, lost=2, omega=(0.4, -0.3, 2.5), eul=(0.08, -0.05, 0.3), kr=None, g_r=0.0,
         pos=(0.3, -0.2, 2.4), vel=(0.2, 0.1, 0.0), t_vec=None, rot=None, rot_tel=None):
    """One ft_step from a fixed state (fresh internal states) -> (uf, tau_cmd, ism, ft_tel);
    kr: the on-line drag estimate handed in (default the nominal), g_r the yaw disturbance;
    pos [m], vel [m/s] against the reference (0, 0, 2.5); t_vec (3): filled with ft_outer's
    required thrust per unit mass (world) when given; rot (ROT_N): the turn's fit to start from
    (zeros if not given), rot_tel (1): filled with the turn given to the command."""
    ref = np.zeros(9); ref[2] = 2.5
    ism = np.zeros(ISM_N); tel = np.zeros(NTSMC_TEL_N)
    kcache = np.zeros(K_CACHE_N); kcache[6] = -1.0
    uf, tau, f_idle, _ = ft_step(np.array(pos, dtype=float), np.array(vel, dtype=float), np.array(eul),
                              np.array(omega), ref, np.zeros(3), np.zeros(3),
                              np.array([0.3, -0.2, g_r]), lost, t, 0.01, np.array([0.0, 0.0, 1.0]),
                              np.zeros(3), np.array([0.3, -0.2]), p[pp.P["MDL_KR"]] if kr is None else kr,
                              1.0, kcache, p, DT, np.zeros(3) if t_vec is None else t_vec, np.zeros(2),
                              np.zeros(FT_INNER_WORK_N), np.zeros(NTSMC_WORK_N), ism, tel,
                              np.zeros(ROT_N) if rot is None else rot, np.zeros(3),
                              np.zeros(1) if rot_tel is None else rot_tel)
    return uf, tau, ism, tel


@pytest.mark.parametrize("lost", [1, 2, 3, 4])
def test_the_ntsmc_flies_the_spin_up_then_hands_over_to_the_linear_law(lost):
    omega = (0.4, -0.3, 2.5 if lost in (2, 4) else -2.5)
    hand = dict(FT_NT_UNTIL=1.0, FT_NT_LIN_DT=0.5)
    ntsmc = step(prm(CTL_FT_LAW=3), 0.5, lost, omega)
    linear = step(prm(CTL_FT_LAW=2), 0.5, lost, omega)
    assert abs(ntsmc[1] - linear[1]) > 1e-3                  # the two laws differ in this state
    during = step(prm(CTL_FT_LAW=2, **hand), 0.5, lost, omega)
    assert during[:2] == pytest.approx(ntsmc[:2], rel=1e-12, abs=1e-15)
    half = step(prm(CTL_FT_LAW=2, **hand), 1.25, lost, omega)
    both = [step(prm(CTL_FT_LAW=law), 1.25, lost, omega)[1] for law in (3, 2)]
    assert half[1] == pytest.approx(0.5 * (both[0] + both[1]), rel=1e-9)
    after = step(prm(CTL_FT_LAW=2, **hand), 1.6, lost, omega)
    assert after[:2] == pytest.approx(step(prm(CTL_FT_LAW=2), 1.6, lost, omega)[:2], rel=1e-12)


def test_the_integral_sliding_mode_starts_where_the_linear_law_starts_to_fly():
    p = prm(CTL_FT_LAW=0, FT_NT_UNTIL=1.0)
    omega = (0.4, -0.3, 2.5)
    assert not step(p, 0.5, 2, omega)[2].any()               # the NTSMC alone: the ISM is not run
    ism = step(p, 1.0 + 0.5 * DT, 2, omega)[2]               # its first tick: restarted at w_a
    assert ism[1] == omega[1]                                # pair on pitch (rotor 2 lost): w_a = q
    assert ism[2] == 0.0


@pytest.mark.parametrize("w", [-5.0, -3.0, 0.0, 2.9, 3.5, 8.0])
def test_rate_guard_acts_only_outside_the_band_and_against_the_rate(w):
    tau = rate_guard(w, 3.0, 30.0, 0.006)
    if abs(w) <= 3.0:
        assert tau == 0.0
    else:
        assert tau * w < 0.0
        assert abs(tau) == pytest.approx(0.006 * 30.0 * (abs(w) - 3.0))


def test_k_fade_removes_the_unactuated_axis_gains_before_the_spin_and_not_after():
    base = dict(CTL_FT_LAW=2, FT_W_MAX=50.0)                  # guard out of the way
    fade = dict(base, FT_K_FADE=2.0)
    # no spin: the faded law does not react to the unactuated axis' rate (p, pair on pitch)
    t0 = [step(prm(**fade), 0.5, 2, (p_u, -0.3, 0.0))[1] for p_u in (0.0, 1.0)]
    assert t0[0] == pytest.approx(t0[1], rel=1e-12)
    u0 = [step(prm(**base), 0.5, 2, (p_u, -0.3, 0.0))[1] for p_u in (0.0, 1.0)]
    assert abs(u0[0] - u0[1]) > 0.05                          # the plain law does, strongly
    # spinning beyond FT_K_FADE x FT_R_MIN: the same law as without the fade
    spun = (0.4, -0.3, 2.5)
    assert step(prm(**fade), 0.5, 2, spun)[1] == step(prm(**base), 0.5, 2, spun)[1]


@pytest.mark.parametrize("law", [0, 2])
def test_the_design_drag_is_the_nominal_one_unless_the_estimate_is_asked_for(law):
    kr_nom = pp.ParamStore().get("MDL_KR")
    low = 0.3 * kr_nom                          # e.g. what a yaw disturbance makes of the estimate
    spun = (0.4, -0.3, 1.5)                     # pole placement (below FT_TAB_R0): kr enters the gains
    nominal = step(prm(CTL_FT_LAW=law), 0.5, 2, spun)
    assert step(prm(CTL_FT_LAW=law), 0.5, 2, spun, kr=low)[:2] == nominal[:2]
    est = prm(CTL_FT_LAW=law, FT_KR_EST=1)
    assert step(est, 0.5, 2, spun)[:2] == nominal[:2]
    assert abs(step(est, 0.5, 2, spun, kr=low)[1] - nominal[1]) > 1e-3
    # after the spin-up (FT_KR_T, then 1 s of blend) the default flies on the estimate
    later = step(prm(CTL_FT_LAW=law), 4.5, 2, spun, kr=low)
    assert later[:2] == step(est, 4.5, 2, spun, kr=low)[:2]
    assert step(prm(CTL_FT_LAW=law, FT_KR_EST=2), 4.5, 2, spun, kr=low)[:2] == step(
        prm(CTL_FT_LAW=law), 4.5, 2, spun)[:2]


def test_spin_ahead_predicts_the_first_order_spin_up_and_fades_to_the_measured_spin():
    kr, izz, d, uf = 6e-3, 1.16e-2, 4.8e-3, 4.9
    tau = izz / kr; r_inf = d * uf / kr
    # at rest: r(h) = r_inf (1 - exp(-h / tau)), the yaw row of eq. 1
    assert spin_ahead(0.0, uf, kr, izz, 0.0, 0.5, 3.0, d) == pytest.approx(r_inf * (1 - math.exp(-0.5 / tau)))
    assert spin_ahead(0.0, uf, kr, izz, 0.0, 100.0, 3.0, d) == pytest.approx(r_inf)
    # a measured extra spin acceleration (g_r) moves the prediction; one against the spin-up
    # that leaves none lets the measured spin stand
    fast = spin_ahead(0.0, uf, kr, izz, 1.0, 0.5, 3.0, d)
    assert fast > spin_ahead(0.0, uf, kr, izz, 0.0, 0.5, 3.0, d)
    assert spin_ahead(0.2, uf, kr, izz, -5.0, 0.5, 3.0, d) == 0.2
    # the schedule is the measured spin from r_end on, and never below it before
    for r in (0.0, 0.5, 1.0, 2.0, 2.9, 3.0, 4.0):
        s_ = spin_ahead(r, uf, kr, izz, 0.0, 0.5, 3.0, d)
        assert s_ >= r
        if r >= 3.0:
            assert s_ == r


def coupling_gain(p, g_r=0.0, lost=2):
    """Torque asked [N m] per rad/s of the unactuated axis' rate (p, pair on pitch; q, on roll),
    before the spin is up (r = 0.1 rad/s in the pair's direction)."""
    r = 0.1 if lost in (2, 4) else -0.1
    rates = [(w, -0.3, r) if lost in (2, 4) else (0.3, w, r) for w in (0.0, 1.0)]
    return abs(step(p, 0.5, lost, rates[1], g_r=g_r)[1] - step(p, 0.5, lost, rates[0], g_r=g_r)[1])


@pytest.mark.parametrize("lost", [1, 2, 3, 4])
def test_r_ahead_on_the_model_lowers_the_early_coupling_gain_and_leaves_a_spun_up_vehicle(lost):
    base = dict(CTL_FT_LAW=2, FT_W_MAX=50.0, FT_R_AHEAD_G=1)
    gain = [coupling_gain(prm(**base, FT_R_AHEAD=h), lost=lost) for h in (0.0, 1.0, 3.0)]
    # the torque asked per rad/s of the unactuated axis' rate falls as the schedule looks ahead
    assert gain[0] > gain[1] > gain[2] > 0.0
    spun = (0.4, -0.3, 3.5)                     # spun up: the prediction no longer moves the schedule
    assert step(prm(**base, FT_R_AHEAD=1.0), 0.5, 2, spun)[1] == step(prm(**base, FT_R_AHEAD=0.0), 0.5, 2,
                                                                        spun)[1]


@pytest.mark.parametrize("lost", [1, 2, 3, 4])
def test_r_ahead_on_the_excess_moves_only_a_spin_up_faster_than_the_model(lost):
    """FT_R_AHEAD_G 2 alone (FT_R_SLOW off: a yaw disturbance against the spin-up also lowers the
    schedule's floor, tested below)."""
    base = dict(CTL_FT_LAW=2, FT_W_MAX=50.0, FT_R_AHEAD=1.0, FT_R_AHEAD_G=2, FT_R_SLOW=0.0)
    off = coupling_gain(prm(CTL_FT_LAW=2, FT_W_MAX=50.0, FT_R_AHEAD=0.0, FT_R_SLOW=0.0), lost=lost)
    sgn = 1.0 if lost in (2, 4) else -1.0       # the spin the pair drives: r > 0 for rotors 2, 4
    assert coupling_gain(prm(**base), lost=lost) == pytest.approx(off, rel=1e-12)       # no excess
    assert coupling_gain(prm(**base), g_r=-2.0 * sgn, lost=lost) == pytest.approx(off, rel=1e-12)
    assert coupling_gain(prm(**base), g_r=3.0 * sgn, lost=lost) < 0.7 * off  # a light or low-drag draw


def outer_t_vec(law, t_since_switch=5.0, g_r=0.0, lost=2, **kw):
    """ft_step's required thrust per unit mass (world) for a 20 m position error, at rest; g_r
    [rad/s^2] the estimators' yaw disturbance."""
    out = np.zeros(3)
    step(prm(CTL_FT_LAW=law, **kw), t_since_switch, lost, g_r=g_r, pos=(20.0, 0.0, 2.5), vel=(0.0, 0.0, 0.0),
         t_vec=out)
    return out


def tilt_of(tv):
    return math.atan2(math.hypot(tv[0], tv[1]), tv[2])


@pytest.mark.parametrize("law", [0, 2, 3])
def test_the_outer_loop_limits_are_the_laws_own(law):
    """A 20 m position error saturates the FT position loop: the thrust direction's tilt is
    FT_TILT_MAX for the linear law and the default (FT_NT_TILT_MAX for the NTSMC), and with the
    tilt out of the way the horizontal acceleration is FT_ACC_MAX (FT_NT_ACC_MAX)."""
    own, other = ("FT_NT_", "FT_") if law == 3 else ("FT_", "FT_NT_")
    tv = outer_t_vec(law, **{own + "TILT_MAX": 0.3, other + "TILT_MAX": 0.9})
    assert tilt_of(tv) == pytest.approx(0.3)
    assert tv[0] < 0.0                                       # toward the reference
    tv = outer_t_vec(law, **{own + "TILT_MAX": 1.3, own + "ACC_MAX": 4.0, other + "ACC_MAX": 9.0})
    assert abs(tv[0]) == pytest.approx(4.0)                  # no wind, no drag at rest: t_x = a_x


@pytest.mark.parametrize("law", [0, 2])
def test_the_spin_up_has_its_own_outer_loop_limits_then_hands_back_over_half_a_second(law):
    """FT_SU_TILT for FT_SU_T s after the switch, then linearly back to FT_TILT_MAX over 0.5 s;
    likewise FT_SU_ACC against FT_ACC_MAX; 0 s turns the spin-up's limits off."""
    lim = dict(FT_TILT_MAX=0.4, FT_SU_TILT=1.0, FT_SU_T=1.25, FT_ACC_MAX=20.0, FT_SU_ACC=20.0)
    assert tilt_of(outer_t_vec(law, 0.01, **lim)) == pytest.approx(1.0)
    assert tilt_of(outer_t_vec(law, 1.25, **lim)) == pytest.approx(1.0)
    assert tilt_of(outer_t_vec(law, 1.5, **lim)) == pytest.approx(0.7)
    assert tilt_of(outer_t_vec(law, 1.75, **lim)) == pytest.approx(0.4)
    assert tilt_of(outer_t_vec(law, 0.5, **dict(lim, FT_SU_T=0.0))) == pytest.approx(0.4)
    acc = dict(FT_TILT_MAX=1.3, FT_SU_TILT=1.3, FT_SU_T=1.25, FT_ACC_MAX=4.0, FT_SU_ACC=12.0)
    assert abs(outer_t_vec(law, 0.5, **acc)[0]) == pytest.approx(12.0)
    assert abs(outer_t_vec(law, 1.5, **acc)[0]) == pytest.approx(8.0)
    assert abs(outer_t_vec(law, 3.0, **acc)[0]) == pytest.approx(4.0)


@pytest.mark.parametrize("law", [0, 2])
@pytest.mark.parametrize("lost", [1, 2, 3, 4])
def test_a_yaw_disturbance_against_the_spin_up_gets_more_collective_in_the_spin_up_window(law, lost):
    """FT_SU_AZ: in the spin-up window (FT_SU_T, handed back over 0.5 s) the outer loop asks for
    the upward acceleration whose yaw torque d m a makes up for a yaw disturbance g_r against
    the spin the pair drives (Izz |g_r|), capped at FT_SU_AZ; none for a disturbance along the
    spin-up, after the window, or with FT_SU_AZ 0."""
    base = dict(FT_SU_T=1.25, FT_SU_AZ=3.0)
    ps = pp.ParamStore()
    g = ps.get("MDL_G")
    a_per_g = ps.get("MDL_IZZ") / (ps.get("MDL_D") * ps.get("MDL_MASS"))   # [m/s^2 per rad/s^2]
    against = -1.0 if lost in (2, 4) else 1.0                            # the pair spins r > 0 for 2, 4
    up = lambda t, g_r, **kw: outer_t_vec(law, t, g_r, lost, **dict(base, **kw))[2] - g  # noqa: E731
    assert up(0.5, 0.0) == pytest.approx(0.0, abs=1e-12)
    assert up(0.5, 0.4 * against) == pytest.approx(0.4 * a_per_g)
    assert up(0.5, 5.0 * against) == pytest.approx(3.0)                  # capped
    assert up(1.5, 5.0 * against) == pytest.approx(1.5)                  # handed back ...
    assert up(1.75, 5.0 * against) == pytest.approx(0.0, abs=1e-12)      # ... over 0.5 s
    assert up(0.5, -5.0 * against) == pytest.approx(0.0, abs=1e-12)      # along the spin-up
    assert up(0.5, 5.0 * against, FT_SU_AZ=0.0) == pytest.approx(0.0, abs=1e-12)
    assert up(0.5, 5.0 * against, FT_SU_T=0.0) == pytest.approx(0.0, abs=1e-12)


def test_the_ntsmc_gets_no_spin_up_collective():
    g = pp.ParamStore().get("MDL_G")
    assert outer_t_vec(3, 0.5, -5.0, 2, FT_SU_T=1.25, FT_SU_AZ=3.0)[2] == pytest.approx(g)


def test_the_ntsmc_keeps_its_own_limits_in_the_spin_up():
    tv = outer_t_vec(3, 0.5, FT_NT_TILT_MAX=0.3, FT_SU_TILT=1.0, FT_SU_T=1.25)
    assert tilt_of(tv) == pytest.approx(0.3)


def test_slow_spin_up_ratio_is_the_expected_spin_up_rate_over_the_models_clamped():
    p = prm(FT_R_SLOW=0.5)
    acc_m = p[pp.P["MDL_D"]] * 6.0 / p[pp.P["MDL_IZZ"]]     # the design model's spin-up at uf = 6 N
    assert slow_spin_up_ratio(6.0, 0.0, p) == 1.0
    assert slow_spin_up_ratio(6.0, 1.0, p) == 1.0               # a yaw disturbance with the spin-up
    assert slow_spin_up_ratio(6.0, -0.3 * acc_m, p) == pytest.approx(0.7, rel=1e-12)
    assert slow_spin_up_ratio(6.0, -0.9 * acc_m, p) == 0.5      # clamped to FT_R_SLOW
    assert slow_spin_up_ratio(6.0, -0.9 * acc_m, prm(FT_R_SLOW=0.0)) == 1.0     # off


@pytest.mark.parametrize("lost", [1, 2, 3, 4])
def test_r_slow_lowers_the_schedule_floor_as_a_lower_r_min_would_under_a_yaw_torque_against_the_spin(lost):
    """Below the floor, FT_R_SLOW schedules the gains on FT_R_MIN x the ratio: the same torque as
    FT_R_MIN set to that product (the fades of the equilibrium and the idle rotor are 0 at this
    spin either way); a yaw disturbance along the spin-up leaves the schedule alone."""
    sgn = 1.0 if lost in (2, 4) else -1.0
    rates = (0.4, -0.3, 0.2 * sgn)
    base = dict(CTL_FT_LAW=2, FT_W_MAX=50.0, FT_R_SLOW=0.0, FT_SU_AZ=0.0)   # no spin-up collective here
    uf = step(prm(**base), 0.5, lost, rates)[0]
    acc_m = pp.ParamStore().get("MDL_D") * uf / pp.ParamStore().get("MDL_IZZ")
    g_r = -0.3 * acc_m * sgn                                   # against the spin-up: ratio 0.7
    slow = step(prm(**dict(base, FT_R_SLOW=0.5)), 0.5, lost, rates, g_r=g_r)[1]
    assert slow == pytest.approx(step(prm(**base, FT_R_MIN=0.7), 0.5, lost, rates, g_r=g_r)[1], rel=1e-9)
    assert slow != pytest.approx(step(prm(**base), 0.5, lost, rates, g_r=g_r)[1], rel=1e-3)
    assert (step(prm(**dict(base, FT_R_SLOW=0.5)), 0.5, lost, rates, g_r=-g_r)[1]
            == step(prm(**base), 0.5, lost, rates, g_r=-g_r)[1])


def test_the_pair_torque_share_is_ft_alloc_tq_for_laws_0_and_2_and_none_for_the_ntsmc():
    """FT_ALLOC_TQ: the share of the pair's torque before the collective in the three-rotor
    allocation; the NTSMC (law 3) keeps the collective first."""
    for law in (0, 2):
        assert pair_torque_share(prm(CTL_FT_LAW=law)) == pytest.approx(0.5)
        assert pair_torque_share(prm(CTL_FT_LAW=law, FT_ALLOC_TQ=0.8)) == pytest.approx(0.8)
    assert pair_torque_share(prm(CTL_FT_LAW=3, FT_ALLOC_TQ=0.8)) == 0.0


@pytest.mark.parametrize("lost", [2, 3])
def test_the_turn_given_to_the_position_command_is_reported_and_only_for_laws_0_and_2(lost):
    """FT_ROT_R: at a fast spin, with a fitted turn of the inner loop of 0.5 rad, the horizontal
    command is turned back by 0.5 rad, and that angle is the stage's telemetry (ft_rot); the
    NTSMC (law 3) and FT_ROT_R 0 turn nothing and report 0."""
    spin = 10.0 if lost == 2 else -10.0
    c2 = 0.04                                 # <|c|^2> of the fit: a command of 0.2, 11 deg
    fit = np.zeros(ROT_N); fit[4] = c2 * math.cos(0.5); fit[5] = c2 * math.sin(0.5); fit[6] = c2
    angle = {}
    for name, p in (("on", prm(CTL_FT_LAW=2)), ("off", prm(CTL_FT_LAW=2, FT_ROT_R=0.0)),
                    ("ntsmc", prm(CTL_FT_LAW=3))):
        t_vec, rot_tel = np.zeros(3), np.full(1, np.nan)
        step(p, 5.0, lost, (0.4, -0.3, spin), t_vec=t_vec, rot=fit.copy(), rot_tel=rot_tel)
        angle[name] = (math.atan2(t_vec[1], t_vec[0]), rot_tel[0])
    assert angle["on"][1] == pytest.approx(0.5)
    turned = (angle["on"][0] - angle["off"][0] + math.pi) % (2.0 * math.pi) - math.pi
    assert turned == pytest.approx(-0.5, abs=1e-9)
    assert angle["off"][1] == 0.0 and angle["ntsmc"][1] == 0.0


def test_the_spin_up_wobble_is_ft_wob_a_scaled_by_the_spin_up_collectives_share():
    p = prm(FT_WOB_A=0.5, FT_SU_AZ=3.0)
    assert spin_up_wobble(0.0, p) == 0.0
    assert spin_up_wobble(1.2, p) == pytest.approx(0.5 * 1.2 / 3.0)
    assert spin_up_wobble(3.0, p) == pytest.approx(0.5)
    assert spin_up_wobble(1.2, prm(FT_WOB_A=0.0, FT_SU_AZ=3.0)) == 0.0
    assert spin_up_wobble(1.2, prm(FT_WOB_A=0.5, FT_SU_AZ=0.0)) == 0.0


@pytest.mark.parametrize("lost", [1, 2, 3, 4])
def test_the_wobble_moves_the_torque_only_against_a_yaw_disturbance_in_the_spin_up(lost):
    """Laws 0 and 2 in the spin-up window with a yaw disturbance against the spin-up: the torque
    command follows the wobble (it differs with FT_WOB_A 0, and over a period it swings both
    ways about the one without); along the spin-up, after the window, or for the NTSMC, the
    wobble changes nothing."""
    omega = (0.4, -0.3, 0.8 if lost in (2, 4) else -0.8)
    against = -5.0 if lost in (2, 4) else 5.0                     # rad/s^2, yaw, against the spin
    on, off = dict(FT_WOB_A=0.5, FT_WOB_F=2.0), dict(FT_WOB_A=0.0)
    for law in (0, 2):
        d = [step(prm(CTL_FT_LAW=law, **on), t, lost, omega, g_r=against)[1]
             - step(prm(CTL_FT_LAW=law, **off), t, lost, omega, g_r=against)[1]
             for t in np.arange(0.3, 0.8, 0.05)]
        assert max(d) > 1e-3 and min(d) < -1e-3
        for t, g_r in ((0.5, -against), (2.0, against)):
            assert (step(prm(CTL_FT_LAW=law, **on), t, lost, omega, g_r=g_r)[1]
                    == step(prm(CTL_FT_LAW=law, **off), t, lost, omega, g_r=g_r)[1])
    assert (step(prm(CTL_FT_LAW=3, **on), 0.5, lost, omega, g_r=against)[1]
            == step(prm(CTL_FT_LAW=3, **off), 0.5, lost, omega, g_r=against)[1])
