"""Fault-tolerant law under an inner-loop disturbance (laws/fault_tolerant.py) and the
yaw-axis inertia fit that stands in for the fault-free one (estimation/effectiveness.py)."""
import numpy as np
import pytest

from autopilot.estimation import effectiveness as effm
from autopilot.laws.fault_tolerant import ft_disturbance_equilibrium, tilt_error_scale
from autopilot.laws.ft_model import NX, ft_linear_model

IXX, IYY, IZZ, KR, TAU = 6.4e-3, 6.9e-3, 1.3e-2, 8e-3, 0.02


def equilibrium(r, axis, gp, gq, n_max=1.0, r_min=0.1):
    xs = np.zeros(NX)
    tau = ft_disturbance_equilibrium(r, axis, IXX, IYY, IZZ, KR, gp, gq, n_max, r_min, xs)
    return xs, tau


@pytest.mark.parametrize("axis,r", [(1, 2.3), (1, 6.0), (0, -2.3), (0, -6.0)])
def test_equilibrium_is_a_steady_state_of_the_model(axis, r):
    gp, gq = 1.1, -0.7                                   # rad/s^2, body axes
    xs, tau = equilibrium(r, axis, gp, gq)
    # the caller cancels the actuated axis' own disturbance on top (ft_inner)
    ia, ga = (IXX, gp) if axis == 0 else (IYY, gq)
    u = tau - ia * ga
    xs = xs.copy(); xs[4] = u
    A, B, E = ft_linear_model(r, axis, IXX, IYY, IZZ, KR, TAU)
    resid = A @ xs + B[:, 0] * u + E @ np.array([gp, gq])
    assert np.abs(resid).max() < 1e-9
    assert np.hypot(xs[0], xs[1]) > 0.01                 # a tilt is needed: the axis cannot be torqued


@pytest.mark.parametrize("axis,r", [(1, 3.0), (0, -3.0)])
def test_equilibrium_has_the_least_tilt(axis, r):
    gp, gq = 0.8, 0.4
    xs, _ = equilibrium(r, axis, gp, gq)
    n0 = np.hypot(xs[0], xs[1])
    # every other steady state differs by the null direction of the balance equation
    if axis == 1:
        c = np.array([KR * r, (IZZ - IYY) * r * r])
    else:
        c = np.array([(IXX - IZZ) * r * r, KR * r])
    null = np.array([-c[1], c[0]]) / np.linalg.norm(c)
    for s in (-0.2, -0.05, 0.05, 0.2):
        other = xs[0:2] + s * null
        assert c @ other == pytest.approx(c @ xs[0:2])    # also balances the disturbance
        assert np.linalg.norm(other) > n0


def test_equilibrium_tilt_falls_with_the_spin_and_is_clamped():
    n = [np.hypot(*equilibrium(r, 1, 1.7, 0.0)[0][0:2]) for r in (2.0, 3.0, 4.0, 8.0)]
    assert all(a > b for a, b in zip(n, n[1:]))
    xs, _ = equilibrium(1.5, 1, 50.0, 0.0, n_max=0.35)
    assert np.hypot(xs[0], xs[1]) == pytest.approx(0.35)
    xs, tau = equilibrium(0.05, 1, 1.7, 0.0, r_min=0.1)  # no spin yet: nothing asked
    assert not xs.any() and tau == 0.0


def test_yaw_fit_recovers_inertia_and_drag_from_a_spin_up():
    """Izz r' = tau_r - kr r, spin-up from rest with a varying yaw torque, noisy r'."""
    izz_true, kr_true, izz_nom, kr_nom = 1.5e-2, 8.5e-3, 1.16e-2, 6e-3
    rng = np.random.default_rng(3)
    st = np.zeros(6)
    effm.rls2_reset(st, 0, 1.0 / izz_nom, -kr_nom / izz_nom, 1e4, 1.0)
    dt, r = 0.002, 0.0
    for k in range(3000):                                # 6 s
        tau = 0.02 + 0.002 * np.sin(1.3 * k * dt)
        rdot = (tau - kr_true * r) / izz_true
        effm.rls2_update(st, 0, tau, r, rdot + 0.02 * rng.standard_normal(), 1.0 - dt / 20.0)
        r += rdot * dt
    s = effm.yaw_scale(st, 0, izz_nom, 0.5, 2.0)
    assert s == pytest.approx(izz_true / izz_nom, rel=0.03)
    assert -st[1] / st[0] == pytest.approx(kr_true, rel=0.05)


def test_yaw_scale_is_clamped():
    st = np.zeros(6)
    effm.rls2_reset(st, 0, 1.0 / 1e-3, 0.0, 1.0, 1.0)    # a = 1 / Izz far too large
    assert effm.yaw_scale(st, 0, 1.16e-2, 0.5, 2.0) == 0.5
    effm.rls2_reset(st, 0, -1.0, 0.0, 1.0, 1.0)          # nonsense sign
    assert effm.yaw_scale(st, 0, 1.16e-2, 0.5, 2.0) == 2.0


def test_idle_rotor_cancels_only_the_disturbance_it_can_push_against():
    from autopilot import params as pp
    from autopilot.laws.fault_tolerant import ft_idle_rotor, pair_layout
    prm = pp.ParamStore().pack()
    axis, _, _, idle = pair_layout(2)                    # pair on pitch, rotor 4 idle: tp = +l f4
    g = np.array([-1.5, 0.3])                            # roll disturbance that +tp opposes
    f = ft_idle_rotor(3.0, axis, idle, IXX, g, 0.255, prm)
    assert f == pytest.approx(IXX * 1.5 / 0.255)         # 0.04 N: under FT_IDLE_FMAX
    assert g[0] == pytest.approx(0.0, abs=1e-12) and g[1] == 0.3
    g = np.array([+1.5, 0.3])                            # would need a pull: nothing
    assert ft_idle_rotor(3.0, axis, idle, IXX, g, 0.255, prm) == 0.0 and g[0] == 1.5
    g = np.array([-1.5, 0.3])
    assert ft_idle_rotor(6.0, axis, idle, IXX, g, 0.255, prm) == 0.0   # fast spin: faded out
    g = np.array([-500.0, 0.0])                          # clamped at FT_IDLE_FMAX
    assert ft_idle_rotor(3.0, axis, idle, IXX, g, 0.255, prm) == pytest.approx(prm[pp.I_FT_IDLE_FMAX])


@pytest.mark.parametrize("lost", [1, 2, 3, 4])
def test_spin_governor_pushes_the_idle_rotor_only_beyond_the_cap_and_books_its_torque(lost):
    """laws/fault_tolerant.py spin_governor: nothing up to FT_SPIN_CAP (or with it 0), then
    FT_SPIN_K per rad/s of excess up to FT_SPIN_FMAX; the idle rotor's torque on the unactuated
    axis is added to the disturbance the equilibrium balances, with the rotor's mixer sign."""
    from autopilot import model as md
    from autopilot import params as pp
    from autopilot.laws.fault_tolerant import pair_layout, spin_governor
    ps = pp.ParamStore()
    ps.update({"FT_SPIN_CAP": 10.0, "FT_SPIN_K": 0.5, "FT_SPIN_FMAX": 1.2})
    prm = ps.pack()
    axis, _, _, idle = pair_layout(lost)
    sgn_r = 1.0 if lost in (2, 4) else -1.0              # the way the vehicle spins
    g = np.array([0.2, -0.1])
    assert spin_governor(sgn_r * 9.9, axis, idle, IXX, g, 0.255, prm) == 0.0
    assert g.tolist() == [0.2, -0.1]
    f = spin_governor(sgn_r * 11.0, axis, idle, IXX, g, 0.255, prm)
    assert f == pytest.approx(0.5)
    ua = 1 - axis
    sgn = md.TP_SIGN[idle] if ua == 0 else md.TQ_SIGN[idle]
    assert sgn != 0.0
    assert g[ua] == pytest.approx((0.2, -0.1)[ua] + sgn * 0.255 * 0.5 / IXX)
    assert g[axis] == (0.2, -0.1)[axis]
    assert spin_governor(sgn_r * 30.0, axis, idle, IXX, np.zeros(2), 0.255, prm) == pytest.approx(1.2)
    # its yaw torque opposes the pair's, i.e. the spin: the idle rotor turns the other way
    _, pa, pb, _ = pair_layout(lost)
    assert md.TR_SIGN[idle] == -md.TR_SIGN[pa] == -md.TR_SIGN[pb]
    assert md.TR_SIGN[pa] * sgn_r > 0.0
    ps.update({"FT_SPIN_CAP": 0.0})
    off = ps.pack()
    assert spin_governor(sgn_r * 30.0, axis, idle, IXX, np.zeros(2), 0.255, off) == 0.0


def test_actuated_axis_disturbance_weight_fades_out_over_the_last_rad_s_below_the_limit():
    from autopilot import params as pp
    from autopilot.laws.fault_tolerant import actuated_g_weight
    ps = pp.ParamStore()
    ps.update({"FT_GA_R_MAX": 6.0})
    prm = ps.pack()
    assert [actuated_g_weight(r, prm) for r in (0.0, 4.9, -5.0, 5.5, -5.75, 6.0, 12.0)] == pytest.approx(
        [1.0, 1.0, 1.0, 0.5, 0.25, 0.0, 0.0])
    ps.update({"FT_GA_R_MAX": 0.0})
    assert actuated_g_weight(40.0, ps.pack()) == 1.0


def test_tilt_error_scale_makes_the_error_the_angle_and_keeps_it_growing_past_90_deg():
    def err(theta, fac_max=10.0):
        nb = (np.sin(theta) * 0.6, np.sin(theta) * -0.8, np.cos(theta))   # unit, any azimuth
        return np.sin(theta) * tilt_error_scale(nb[0], nb[1], nb[2], fac_max)
    for theta in (0.01, 0.3, 1.0, np.pi / 2, 2.0, 2.8):
        assert err(theta) == pytest.approx(theta, rel=1e-9)
    assert err(0.1) == pytest.approx(np.sin(0.1), rel=2e-3)      # small angles: the sine, as before
    errs = [err(t) for t in np.linspace(0.1, 2.8, 28)]
    assert np.all(np.diff(errs) > 0)                              # the sine falls past 90 deg; this does not
    assert tilt_error_scale(0.0, 0.0, 1.0, 3.0) == 1.0            # on target
    assert tilt_error_scale(0.0, 0.0, -1.0, 3.0) == 1.0           # upside down exactly: no direction to scale
    assert err(2.8, 3.0) == pytest.approx(3.0 * np.sin(2.8))      # capped
    assert err(2.0, 1.0) == pytest.approx(np.sin(2.0))            # 1: the sine itself
