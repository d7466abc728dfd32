"""Estimates that run only after a rotor loss, in the air: the yaw-axis inertia fit and the
rotational drag kr.

Both take the NDE-filtered yaw signals (estimation/nde.py yaw_signals: the same filter, the
same lag on every signal).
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


@njit(cache=True, inline="always")
def yaw_fit_enabled(prm):
    """The yaw-axis fit runs (FT_YEFF_TC > 0) after a loss that came before the fault-free fit
    was ready."""
    return prm[pp.I_FT_YEFF_TC] > 0.0


@njit(cache=True, inline="always")
def yaw_fit_step(yeff, iscale, tau_r, r, r_dot, t_since_switch, prm, dt):
    """One tick of dt [s] of the yaw-axis fit yeff (E_AX) on the filtered yaw torque tau_r
    [N m], rate r [rad/s] and its rate r_dot [rad/s^2], forgetting time constant FT_YEFF_TC;
    returns the inertia scale: the fit's (clamped to [0.5, 2]) from FT_YEFF_T s after the
    switch (t_since_switch [s]), iscale before."""
    izz = prm[md.I_IZZ]; t_fit = prm[pp.I_FT_YEFF_T]
    effm.rls2_update(yeff, 0, tau_r, r, r_dot, 1.0 - dt / prm[pp.I_FT_YEFF_TC])
    if t_since_switch >= t_fit:
        iscale = effm.yaw_scale(yeff, 0, izz, 0.5, 2.0)
    return iscale


@njit(cache=True, inline="always")
def drag_step(kr_est, iscale, tau_r, r, r_dot, prm, dt):
    """One tick of dt [s] of the rotational drag estimate [N m s] from the yaw balance on the
    filtered signals (as yaw_fit_step), with the inertia scale iscale; held while |r| <= 1 rad/s."""
    izz = prm[md.I_IZZ]; kr = prm[md.I_KR]; tc = prm[pp.I_FT_KR_TC]
    if abs(r) > 1.0:
        kr_inst = (tau_r - iscale * izz * r_dot) / r
        kr_inst = clip(kr_inst, 0.2 * kr, 5.0 * kr)
        kr_est += min(1.0, dt / tc) * (kr_inst - kr_est)
    return kr_est
