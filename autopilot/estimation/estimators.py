"""The estimation stage of the control core: NDE (eq. 62-63, 65-66), SMD (eq. 64, 67) and the
thrust scale kappa, and the disturbance the laws compensate.

On the ground (not yet airborne since arming) the core holds every estimator at rest on the
measurement (estimators_start, no disturbance, kappa = 1, the effectiveness fit on the
nominal model); in the air they start once (the same reset) and then run every tick
(estimators_step; the roll/pitch effectiveness fit: estimation/effectiveness.py eff_step).
Both wind estimators run whichever the laws use (CTL_EST), so that both can be logged.
"""
from numba import njit

from .. import model as md
from .. import params as pp
from . import effectiveness as effm
from . import nde, smd
from .thrust_scale import kappa_step


@njit(cache=True, inline="always")
def estimators_start(meas, thrust, wrench, bank_nde, bank_smd, eff, inertia_nom, prm):
    """Every estimator at rest on the measurement with no disturbance, and the roll/pitch
    effectiveness fit on the nominal model (inertia_nom (3) [kg m^2], MDL_KR).

    meas (16): the measurement vector (paper frame); thrust (3) [N], wrench (4) [N, N m]: the
    applied world thrust vector and body wrench (model.applied_wrench); bank_nde
    (NDE_ROWS, 3), bank_smd (SMD_ROWS, 2), eff (E_N): the estimators' state.
    """
    vsrc = prm[pp.I_NDE_SRC] > 0.0
    nde.bank_reset(bank_nde, meas, thrust, wrench, vsrc)
    smd.bank_reset(bank_smd, meas)
    effm.eff_reset(eff, inertia_nom, prm[md.I_KR], 1e3)
    effm.eff_iv_reset(eff, meas[12:16], wrench)


@njit(cache=True, inline="always")
def estimators_step(meas, thrust, wrench, lost, t_since_switch, prm, dt, bank_nde, bank_smd, kappa, acc,
                    f_nde, f_smd, g_nde, g_smd):
    """One tick of dt [s] in the air of the NDE bank, the thrust scale and both observers;
    returns the thrust scale kappa after it.

    Arguments as for estimators_start; lost: rotor judged lost (0 none); t_since_switch [s]:
    time since the switch to the FT controller; acc (3): work. Writes the wind estimates
    f_nde, f_smd (3) [N] and the inner-loop estimates g_nde, g_smd (3) [rad/s^2].
    """
    vsrc = prm[pp.I_NDE_SRC] > 0.0
    nde.bank_step(bank_nde, meas, thrust, wrench, prm, vsrc, dt)
    kappa = kappa_step(kappa, bank_nde, prm, vsrc, lost, t_since_switch, dt)
    nde.wind_estimate(bank_nde, kappa, prm, vsrc, f_nde)
    nde.inner_estimate(bank_nde, prm, acc, g_nde)
    smd.wind_estimate(bank_smd, meas, thrust, kappa, prm, dt, f_smd)
    smd.inner_estimate(bank_smd, meas, wrench, prm, acc, dt, g_smd)
    return kappa


@njit(cache=True, inline="always")
def compensated_disturbance(est, f_nde, f_smd, g_nde, g_smd, kappa, bank_nde, f_hat, g_hat):
    """What the laws compensate, from the estimator CTL_EST selects (0 none, 1 SMD, 2 NDE).

    f_hat (3) [N]: the external force estimate plus the thrust-scale part (kappa - 1) T_hat
    that the estimators' model took out of it (T_hat: the NDE-filtered thrust vector);
    g_hat (3) [rad/s^2]: the inner-loop estimate.
    """
    kx = kappa - 1.0
    for k in range(3):
        if est == 2:
            f_hat[k] = f_nde[k] + kx * bank_nde[nde.NDE_THR + k, 0]; g_hat[k] = g_nde[k]
        elif est == 1:
            f_hat[k] = f_smd[k] + kx * bank_nde[nde.NDE_THR + k, 0]; g_hat[k] = g_smd[k]
        else:
            f_hat[k] = 0.0; g_hat[k] = 0.0


@njit(cache=True, inline="always")
def law_disturbance(est, g_hat, bank_nde, meas, wrench, inertia_law, prm, acc_nom, acc_law, out):
    """The inner-loop disturbance g_hat (3) [rad/s^2] of compensated_disturbance (relative to
    the nominal model of eq. 1) re-referred to the model with the inertia inertia_law (3)
    [kg m^2] that the fault-free attitude law uses, in out (3):

        out = g_hat + f_nom(omega, tau) - f_law(omega, tau),

    f the body-rate acceleration of eq. 1, at the signals the estimator's model saw (NDE: the
    filtered body rates and torques; SMD: the measured rates meas[9:12] and the applied
    torques wrench[1:4]). Equal to the estimate an estimator built on f_law would give, so
    that an inertia error is not compensated twice; est as in compensated_disturbance.
    acc_nom, acc_law (3): work.
    """
    if est == 2:
        p = bank_nde[nde.NDE_OM, 0]; q = bank_nde[nde.NDE_OM + 1, 0]; r = bank_nde[nde.NDE_OM + 2, 0]
        tp = bank_nde[nde.NDE_TAU, 0]; tq = bank_nde[nde.NDE_TAU + 1, 0]; tr = bank_nde[nde.NDE_TAU + 2, 0]
    else:
        p = meas[9]; q = meas[10]; r = meas[11]
        tp = wrench[1]; tq = wrench[2]; tr = wrench[3]
    md.body_rate_accel(p, q, r, tp, tq, tr, prm, acc_nom)
    md.body_rate_accel_j(p, q, r, tp, tq, tr, inertia_law, prm[md.I_KR], acc_law)
    for k in range(3):
        out[k] = g_hat[k] + acc_nom[k] - acc_law[k] if est != 0 else 0.0
