"""Estimates that run only after a rotor loss, in the air: the yaw-axis inertia fit and the
rotational drag kr.

Both read the NDE bank (estimation/nde.py: the same filter, the same lag on every signal).
Yaw-axis fit (estimation/effectiveness.py): when fault-free flight gave no inertia estimate
(the loss came first), the spin-up excites Izz r' = tau_r - kr r, and after FT_YEFF_T s
s = Izz_nom a_hat replaces the inertia scale.  Drag: once spinning (|r_hat| > 1 rad/s)
the yaw balance Izz r' = -kr r + tau_r gives kr_inst = (tau_r - s Izz r') / r, clamped to
[0.2, 5] kr_nom and low-passed with time constant FT_KR_TC.
"""
from numba import njit

from .. import model as md
from .. import params as pp
from ..laws.odd import clip
from . import effectiveness as effm
from .nde import NDE_OM, NDE_TAU


@njit(cache=True, inline="always")
def after_loss_step(yeff, iscale, kr_est, bank, use_yaw_fit, t_since_switch, prm, dt):
    """One tick of dt [s] after a loss, in the air; returns (inertia scale, kr [N m s]).

    yeff (E_AX): the yaw fit's state; use_yaw_fit: the inertia scale did not come from
    fault-free flight; t_since_switch [s]: time since the switch to the FT controller.
    """
    izz = prm[md.I_IZZ]; kr = prm[md.I_KR]
    if use_yaw_fit and prm[pp.I_FT_YEFF_TC] > 0.0:
        effm.rls2_update(yeff, 0, bank[NDE_TAU + 2, 0], bank[NDE_OM + 2, 0], bank[NDE_OM + 2, 1],
                         1.0 - dt / prm[pp.I_FT_YEFF_TC])
        if t_since_switch >= prm[pp.I_FT_YEFF_T]:
            iscale = effm.yaw_scale(yeff, 0, izz, 0.5, 2.0)
    rf = bank[NDE_OM + 2, 0]
    if abs(rf) > 1.0:
        kr_inst = (bank[NDE_TAU + 2, 0] - iscale * izz * bank[NDE_OM + 2, 1]) / rf
        kr_inst = clip(kr_inst, 0.2 * kr, 5.0 * kr)
        kr_est += min(1.0, dt / prm[pp.I_FT_KR_TC]) * (kr_inst - kr_est)
    return iscale, kr_est
