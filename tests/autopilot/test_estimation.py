"""NDE filter (eq. 63), SMD observer (eq. 64/67), the thrust scale and the FDD (docs/fdd.md) on
synthetic signals."""
import math
from pathlib import Path

import numpy as np
import pytest

from autopilot import model as md
from autopilot import params as pp
from autopilot.estimation import fdd, fdd_gains, fdd_glr, nde, smd
from autopilot.estimation.thrust_scale import kappa_step

DT = 0.002


def test_nde_filter_gives_the_signal_and_its_two_derivatives():
    st = np.zeros((1, 3))
    w = 0.8
    nde.filter_reset(st, 0, 0.0)
    st[0, 1] = 2.0 * w       # start on the trajectory to skip the transient
    t = 0.0
    errs = []
    for k in range(int(10 / DT)):
        s = 2.0 * math.sin(w * t)
        nde.filter_step(st, 0, s, 30.0, 30.0, 0.8, DT)
        t += DT
        if t > 3:
            # at low frequency the filter is a pure delay of 1/w1 + 2 zeta/w2 (= 87 ms here)
            td = t - (1 / 30.0 + 1.6 / 30.0)
            errs.append((st[0, 0] - 2 * math.sin(w * td), st[0, 1] - 2 * w * math.cos(w * td),
                         st[0, 2] + 2 * w * w * math.sin(w * td)))
    errs = np.abs(np.array(errs)).max(axis=0)
    assert errs[0] < 0.01 * 2 and errs[1] < 0.01 * 1.6 and errs[2] < 0.02 * 1.28


def test_nde_filter_has_unit_dc_gain():
    st = np.zeros((1, 3))
    for _ in range(int(3 / DT)):
        nde.filter_step(st, 0, 1.5, 20.0, 20.0, 0.8, DT)
    assert st[0, 0] == pytest.approx(1.5, abs=1e-6)
    assert abs(st[0, 1]) < 1e-5 and abs(st[0, 2]) < 1e-4


def test_smd_recovers_a_constant_disturbance_from_noisy_velocity():
    rng = np.random.default_rng(3)
    st = np.zeros((1, 2))
    v = 0.0
    d = 0.6                  # m/s^2 unknown to the observer
    zs = []
    for k in range(int(20 / DT)):
        v += DT * (-0.1 * v + d)
        smd.sta_step(st, 0, v + 0.01 * rng.standard_normal(), -0.1 * v, 1.5, 1.1, DT)
        if k * DT > 10:
            zs.append(st[0, 1])
    assert np.mean(zs) == pytest.approx(d, abs=0.03)


def _fdd_run(lost_rotor, *, t_fail, n, noise, seed, inertia_scale=1.0, effectiveness=0.0, pulse=0,
             restore_at=None, rate_gain=0.0):
    """Hover-like body rates and vertical velocity from a simple model (eq. 1 without drag);
    rotor ``lost_rotor`` keeps ``effectiveness`` of its thrust from t_fail on (for ``pulse``
    ticks only when pulse > 0; until ``restore_at`` [s] when given). rate_gain [1/s] > 0: the
    rotor speeds damp the body rates (roll, pitch) as a fault-free attitude loop would, and the
    yaw rate follows the rotors' drag torque. Returns (first rotor found, its time, the FDD
    state, the rotors switched to in order)."""
    rng = np.random.default_rng(seed)
    prm = pp.ParamStore().pack()
    prm[pp.I_MDL_KR] = 0.0
    prm[pp.I_MDL_KT] = 0.0
    ixx, iyy, izz = prm[pp.I_MDL_IXX], prm[pp.I_MDL_IYY], prm[pp.I_MDL_IZZ]
    l, b, m, g, d = prm[pp.I_MDL_ARM], prm[pp.I_MDL_B], prm[pp.I_MDL_MASS], prm[pp.I_MDL_G], prm[pp.I_MDL_D]
    inertia = np.array([ixx, iyy, izz])
    gains = fdd_gains.kalman_gains(DT, prm[pp.I_FDD_RW], prm[pp.I_FDD_RV], prm[pp.I_FDD_QD], prm[pp.I_FDD_QF],
                                   inertia, m)
    st = np.zeros(fdd.F_N)
    fdd.fdd_reset(st)
    work = np.zeros(fdd.FDD_WORK_N)
    w = np.full(4, math.sqrt(m * g / (4.0 * b)))
    meas = np.zeros(16)
    om = np.zeros(3); vz = 0.0
    found_first = (0, None)
    switched = []
    for k in range(n):
        t = k * DT
        eff = np.ones(4)
        if lost_rotor and t >= t_fail and (pulse == 0 or t < t_fail + pulse * DT) and (
                restore_at is None or t < restore_at):
            eff[lost_rotor - 1] = effectiveness
        if rate_gain > 0.0:
            tp, tq = -rate_gain * ixx * om[0], -rate_gain * iyy * om[1]
            fc = m * g / 4.0 + np.array([-tq, -tp, tq, tp]) / (2.0 * l)
            w = np.sqrt(np.maximum(fc, 0.01) / b)
        f = b * w ** 2 * eff
        tp = l * (f[3] - f[1]); tq = l * (f[2] - f[0])
        tr = d * (f[0] - f[1] + f[2] - f[3]) if rate_gain > 0.0 else 0.0
        # true dynamics (possibly heavier than the model); the model's rotors are all healthy
        om = om + DT * np.array([tp / (ixx * inertia_scale), tq / (iyy * inertia_scale), tr / izz])
        vz += DT * (f.sum() / m - g)
        meas[9:12] = om + noise * rng.standard_normal(3)
        meas[5] = vz + 5.0 * noise * rng.standard_normal()
        found = fdd.detect(st, w, meas, gains, 1.0, inertia, True, 1.0, prm[pp.I_FDD_MDL_ERR], t, prm, DT,
                           work)
        if found and found_first[0] == 0:
            found_first = (found, t)
        if found and (not switched or switched[-1] != found or st[fdd.F_NPOST] == 0):
            switched.append(found)
    return found_first[0], found_first[1], st, switched


@pytest.mark.parametrize("rotor", [1, 2, 3, 4])
@pytest.mark.parametrize("noise", [0.01, 0.02])
def test_fdd_names_the_lost_rotor_within_4_ms_and_confirms_it(rotor, noise):
    """Gyro noise 0.01 rad/s (x1 and x2); the first sample after the onset is at t_fail."""
    found, t, st, _ = _fdd_run(rotor, t_fail=1.0, n=int(1.2 / DT), noise=noise, seed=10 + rotor)
    assert found == rotor
    assert 0.0 <= t - 1.0 <= 0.002 + 1e-9                   # the 1st or 2nd sample
    assert st[fdd.F_MODE] == fdd.CONFIRMED and st[fdd.F_NREV] == 0 and st[fdd.F_EFF + rotor - 1] == 0.0
    assert 0.0 <= st[fdd.F_TCONF] - t <= prm_value("FDD_CONF_T")


def prm_value(name):
    return pp.ParamStore().get(name)


def test_fdd_stays_quiet_on_noise_alone():
    for seed in range(10, 15):
        found, _, st, _ = _fdd_run(0, t_fail=0.0, n=int(20 / DT), noise=0.02, seed=seed)
        assert found == 0 and st[fdd.F_NSW] == 0
        assert st[fdd.F_STAT] < 0.5


@pytest.mark.parametrize("effectiveness", [0.5, 0.7])
def test_fdd_flies_on_with_a_partial_loss(effectiveness):
    """A rotor at 50 % effectiveness or more does not switch to the three-rotor law; the slow
    residual reads the loss (telemetry FDD_L2)."""
    found, _, st, _ = _fdd_run(2, t_fail=1.0, n=int(3.0 / DT), noise=0.01, seed=20,
                               effectiveness=effectiveness)
    assert found == 0 and st[fdd.F_NSW] == 0
    assert st[fdd.F_LOE + 1] == pytest.approx(1.0 - effectiveness, abs=0.15)


@pytest.mark.parametrize("rotor", [1, 2, 3, 4])
def test_fdd_does_not_read_the_restore_of_a_partly_lost_rotor_as_the_opposite_rotor_lost(rotor):
    """A rotor at 50 % for 0.1 s, then healthy again, under a rate-damping loop: the regain
    reads, on the rotor's axis, as a loss of the opposite rotor (issue 12, a fresh-clone CI run:
    "loss 2.00", confirmed). Neither the switch nor the confirmation may take it for one; the
    model ends with the rotor (nearly) fully effective again."""
    opposite = (rotor + 1) % 4 + 1
    found, _, st, switched = _fdd_run(rotor, t_fail=1.0, n=int(2.0 / DT), noise=0.01, seed=30 + rotor,
                                      effectiveness=0.5, restore_at=1.1, rate_gain=20.0)
    assert opposite not in switched, switched
    assert st[fdd.F_NCONF] == 0 and st[fdd.F_MODE] == fdd.MONITOR and found in (0, rotor)
    assert st[fdd.F_EFF + opposite - 1] == 1.0
    assert st[fdd.F_LOE + rotor - 1] == pytest.approx(0.0, abs=0.15)


def test_fdd_reverts_a_switch_that_the_data_after_it_do_not_confirm():
    """A 3-tick torque pulse looks like the loss of rotor 2 at first; the data after the switch
    show none: back to the fault-free law, counted and time-stamped."""
    found, t, st, _ = _fdd_run(2, t_fail=1.0, n=int(1.5 / DT), noise=0.01, seed=21, pulse=3)
    assert found == 2
    assert st[fdd.F_MODE] == fdd.MONITOR and st[fdd.F_LOST] == 0 and st[fdd.F_NSW] == 1
    assert st[fdd.F_NREV] == 1 and st[fdd.F_NCONF] == 0
    assert t < st[fdd.F_TREV] <= t + prm_value("FDD_CONF_T") + 1e-9
    assert st[fdd.F_EFF + 1] == 1.0


def test_fdd_glr_bounded_profile_is_the_closed_form_inside_its_bounds_and_clamps_delta_outside():
    """estimation/fdd_glr.py: with the profiled delta inside (lo, hi) the bounded evaluation
    gives the round-3 closed form (L, lam~, T0); sums whose best delta is -3 give, bounded at
    -0.55, the likelihood of delta = -0.55 (a direct maximisation over lam on that slice)."""
    unbounded = (-math.inf, math.inf)
    a, b, c, e, f, p0 = 40.0, 50.0, 5.0, 30.0, 2.0, 1.0 / 0.35 ** 2     # delta ~ 0.01: inside
    for gain in (1.0, 1.5):
        exact = fdd_glr.llr(a, b, c, e, f, p0, gain, 0.5, 1.0, -math.inf, unbounded)
        bounded = fdd_glr.llr(a, b, c, e, f, p0, gain, 0.5, 1.0, -math.inf, (-0.55, 3.1))
        assert bounded == pytest.approx(exact, rel=1e-9)
    a, b, c, e, f = 10.0, 50.0, 20.0, 30.0, -100.0                      # best delta about -3
    ep = e + p0
    lam_u = (a - c * f / ep) / (b - c * c / ep)
    assert (f - lam_u * c) / ep < -1.0
    _, lam, t0 = fdd_glr.llr(a, b, c, e, f, p0, 1.0, 0.5, 1.0, -math.inf, (-0.55, 3.1))
    grid = np.linspace(-3.0, 3.0, 60001)
    q = grid * a - 0.55 * f - 0.5 * grid ** 2 * b - 0.5 * 0.55 ** 2 * ep + 0.55 * grid * c
    assert lam == pytest.approx(grid[np.argmax(q)], abs=1e-3)
    ll0 = fdd_glr.ll_prof(0.0, a, b, c, ep, f, (-0.55, 3.1))
    assert t0 == pytest.approx(2.0 * (q.max() - ll0), rel=1e-6)


ROOT = Path(__file__).resolve().parents[2]
TAKEOFF_LOSSES = ROOT / "tests" / "data" / "fdd_takeoff_losses.npz"


def _replay_switches(rec, case, **params):
    """Replay recorded case ``case`` of TAKEOFF_LOSSES through fdd.detect (``rec``:
    tools/record_fdd_inputs.py, its replay and column layout) with the shipped
    parameters (``params`` overriding some): the (time, rotor) of each switch, the final state,
    the failure time and the lost rotor."""
    data = np.load(TAKEOFF_LOSSES)
    inputs = data[f"inputs_{case}"]
    store = pp.ParamStore()
    for name, value in params.items():
        store.set(name, value)
    switches = []

    def on_tick(k, found, st):
        if found and (not switches or switches[-1][1] != found):
            switches.append((inputs[k, rec.T], found))

    st = rec.replay(inputs, data["kal"], store.pack(), on_tick)
    return switches, st, float(data[f"t_fail_{case}"]), int(data[f"rotor_{case}"])


@pytest.mark.parametrize("case", [0, 1])
def test_fdd_names_a_rotor_lost_soon_after_lift_off_and_not_its_opposite(case, tool):
    """Regression data (tests/data/fdd_takeoff_losses.npz, tools/record_fdd_inputs.py): two ground
    take-offs of scenarios/hover.toml, seed 0, a rotor lost 1.2 s (rotor 2, model error 0) and
    0.6 s (rotor 4, model error 0.7) after lift-off, before the FDD's model-error prior narrows
    (FDD_MDL_ERR0 = 1.5 until FDD_EST_T). The shipped pymavlink example met the same case (a
    loss right after the take-off; 1 of 3 fresh-clone CI runs): rotor 4 named for a lost rotor 2,
    reverted, rotor 2 named 52 ms late. The right rotor first, within 8 ms, confirmed."""
    switches, st, t_fail, rotor = _replay_switches(tool("record_fdd_inputs"), case)
    assert switches and switches[0][1] == rotor, switches
    assert switches[0][0] - t_fail <= 0.008 + 1e-9
    assert len(switches) == 1 and st[fdd.F_NREV] == 0
    assert st[fdd.F_MODE] == fdd.CONFIRMED and st[fdd.F_LOST] == rotor


@pytest.mark.parametrize("case", [0, 1])
def test_fdd_with_an_unbounded_model_error_names_the_opposite_rotor_on_the_recorded_lift_offs(
        case, tool):
    """The same data with the model error's profile unbounded (FDD_MDL_LO/HI beyond +-1e3, the
    round-3 test) and round 5's take-in (FDD_TAKE_AGE 0): the opposite rotor is named first. This
    is what the bounds fix, and shows the data above hold the case. (With round 6's take-in and
    no bounds, case 0's loss is taken in as a partial one and never switched: the bounds are
    what makes the take-in safe.)"""
    switches, _, _, rotor = _replay_switches(tool("record_fdd_inputs"), case, FDD_MDL_LO=-1e9, FDD_MDL_HI=1e9,
                                             FDD_TAKE_AGE=0)
    assert switches and switches[0][1] == (rotor + 1) % 4 + 1, switches


def test_thrust_scale_converges_to_the_vertical_balance_and_waits_out_the_spin_up():
    """A steady climb at 0.4 m/s with a thrust 20 % short of the model (kappa = 1.25): the
    filtered balance m (a_z + g) + kt v_z = kappa T_z gives kappa; not updated in the spin-up
    after a loss (FT_I_HOLD), nor with too little vertical thrust."""
    prm = pp.ParamStore().pack()
    m, g, kt = prm[md.I_M], prm[md.I_G], prm[md.I_KT]
    kappa_true = 1.25
    bank = np.zeros((nde.NDE_ROWS, 3))
    bank[nde.NDE_POS + 2] = (3.0, 0.4, 0.0)                  # z, v_z, a_z (NDE_SRC = 0: position rows)
    bank[nde.NDE_THR + 2, 0] = (m * g + kt * 0.4) / kappa_true
    tc, hold = prm[pp.I_THR_SCALE_TC], prm[pp.I_FT_I_HOLD]
    assert tc > 0.0
    k = 1.0
    for _ in range(int(10 * tc / DT)):
        k = kappa_step(k, bank, prm, False, 0, 0.0, DT)
    assert k == pytest.approx(kappa_true, rel=1e-4)                    # 10 time constants
    assert kappa_step(1.0, bank, prm, False, 2, 0.5 * hold, DT) == 1.0          # spin-up: held
    assert kappa_step(1.0, bank, prm, False, 2, hold, DT) > 1.0                 # after it: runs
    vel = bank.copy()                                        # NDE_SRC = 1: velocity rows (v, a)
    vel[nde.NDE_POS + 2] = (0.4, 0.0, 0.0)
    assert kappa_step(1.0, vel, prm, True, 0, 0.0, DT) == pytest.approx(
        1.0 + min(1.0, DT / tc) * (kappa_true - 1.0))
    bank[nde.NDE_THR + 2, 0] = 0.2 * m * g                   # too little thrust to judge
    assert kappa_step(1.3, bank, prm, False, 0, 0.0, DT) == 1.3
    bank[nde.NDE_THR + 2, 0] = 0.31 * m * g                  # far off: clamped to [0.5, 2]
    for _ in range(int(10 * tc / DT)):
        k = kappa_step(k, bank, prm, False, 0, 0.0, DT)
    assert k == 2.0


def test_the_instrumental_variable_fit_is_not_biased_by_a_noisy_regressor():
    """estimation/effectiveness.py rls2_update_iv: y = a x + c w with x measured with noise (the
    torque of the ESC-reported speeds). Plain least squares reads a too small by var(x) /
    (var(x) + var(noise)) (errors in variables: the inertia too large); the instrument z, the
    true x seen through another filter (the rotor model on the commands), is not."""
    from autopilot.estimation import effectiveness as effm

    rng = np.random.default_rng(7)
    n, a, c = 20000, 40.0, -1.0
    x = np.convolve(rng.standard_normal(n + 20), np.ones(20) / 20, "valid")[:n]   # smooth excitation
    w = np.cumsum(rng.standard_normal(n)) * 0.01
    y = a * x + c * w + 0.5 * rng.standard_normal(n)
    x_meas = x + x.std() * rng.standard_normal(n)           # var(noise) = var(x): plain reads a / 2
    z = x + 0.3 * x.std() * rng.standard_normal(n)          # noise independent of x_meas's
    plain = np.zeros(effm.E_N); iv = np.zeros(effm.E_N)
    effm.rls2_reset(plain, 0, 1.0, 0.0, 1e3, 1e3); effm.rls2_reset(iv, 0, 1.0, 0.0, 1e3, 1e3)
    for k in range(n):
        effm.rls2_update(plain, 0, x_meas[k], w[k], y[k], 1.0)
        effm.rls2_update_iv(iv, 0, x_meas[k], w[k], z[k], w[k], y[k], 1.0)
    assert plain[effm.E_TH] == pytest.approx(a / 2, rel=0.1)     # measured 19.9
    assert iv[effm.E_TH] == pytest.approx(a, rel=0.03)           # measured 39.7
    assert iv[effm.E_TH + 1] == pytest.approx(c, abs=0.1)
