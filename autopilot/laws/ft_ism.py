"""Integral sliding mode with a terminal reaching law around the linear FT law (CTL_FT_LAW 0,
the default).

The issue-13 fallback (docs/fault_tolerant_law.md): the linear reduced-attitude law of
laws/fault_tolerant.py (ft_inner, tau_lin) is the nominal control; an integral sliding
variable on the body rate of the axis the pair torques measures how far the real vehicle
departs from the design model under it, and a terminal reaching law (eq. 18 with the
eq. 68 smoothing, sized in the variable's own units, rad/s) pushes it back.

Design model of the actuated axis a (the pair's: pitch for rotors 2/4, roll for 1/3; o the
other body axis, r the spin), as in laws/fault_tolerant.py, with the design inertia and the
estimated drag kr:

    w_a' = f_a + tau_act / I_a,   f_a = (-kr w_a - c_a r w_o) / I_a + g_a
    c_a = Ixx - Izz (a = pitch),  Izz - Iyy (a = roll);   g_a the estimators' disturbance.

Sliding variable (integral sliding mode: zero at the switch, so there is no reaching phase
and the nominal law's transient is kept):

    sigma = w_a - w_a(t_s) - int_{t_s}^t (f_a + (tau_act - tau_s,act) / I_a) dt     [rad/s]

where tau_s,act is the switching torque through the rotor lag (eq. 4).  On the design model
sigma' = tau_s,act / I_a; on the real vehicle sigma' also carries every model error the axis
sees: inertia (the +-70 % set), drag, gyroscopic coupling, disturbance-estimate error.
Reaching law (terminal, eq. 18 form, 0 < gamma < 1):

    tau_s = -I_a (k sigma + M |sigma|^gamma sgmf(sigma))          clipped to +-FT_ISM_TMAX
    tau_cmd = tau_lin + tau_s

with sgmf of eq. 68 (FT_ISM_ALPHA [s/rad], FT_ISM_EPS [rad/s]): the boundary layer sits in
rad/s, the variable's own unit (the old FT_REACH_M form applied eq. 68 to N m).  The
terminal term M |sigma|^gamma is the stronger one for |sigma| < (M / k)^(1 / (1 - gamma))
(0.06 rad/s at the defaults; the eq. 68 layer is 0.01 rad/s, alpha eps = 5, so that
sgmf reaches 0.99 at its edge), i.e. it sets the finite-time convergence close to the
surface.  Pure: arrays and values in, values out.
"""
from numba import njit

from .. import model as md
from .. import params as pp
from .odd import sgmf

ISM_N = 3          # state: the integral [rad/s], w_a at the switch [rad/s], tau_s,act [N m]


@njit(cache=True, inline="always")
def ism_reaching(sigma, prm):
    """(linear part, terminal part) of the reaching law [rad/s^2] for sigma [rad/s]."""
    term = prm[pp.I_FT_ISM_M] * abs(sigma) ** prm[pp.I_FT_ISM_GAM] * sgmf(
        sigma, prm[pp.I_FT_ISM_ALPHA], prm[pp.I_FT_ISM_EPS])
    return prm[pp.I_FT_ISM_K] * sigma, term


@njit(cache=True, inline="always")
def ism_step(omega, tau_act, g_hat, axis, kr, iscale, t_since_switch, ism, prm, dt, tel):
    """The switching torque tau_s [N m] to add to the linear law's command (module doc).

    omega measured body rates [rad/s]; tau_act the internal pair-torque model [N m] (it
    includes the switching torque sent before); g_hat (2+) the estimators' disturbance
    [rad/s^2]; axis 0 (pair on roll) or 1 (pitch); kr [N m s] the drag in use; iscale the
    design inertia scale; ism (ISM_N) the state, restarted at the switch.  tel (3+): sigma
    [rad/s], the torque tau_s sent and its terminal part -I_a M |sigma|^gamma sgmf(sigma)
    [N m] (before the clip; what the terminal term's share of the command is measured on).
    """
    ixx = prm[md.I_IXX] * iscale; iyy = prm[md.I_IYY] * iscale; izz = prm[md.I_IZZ] * iscale
    r = omega[2]
    if axis == 1:
        wa = omega[1]; ia = iyy
        fa = (-kr * omega[1] - (ixx - izz) * r * omega[0]) / iyy + g_hat[1]
    else:
        wa = omega[0]; ia = ixx
        fa = (-kr * omega[0] - (izz - iyy) * r * omega[1]) / ixx + g_hat[0]
    if t_since_switch < 1.5 * dt:
        ism[0] = 0.0; ism[1] = wa; ism[2] = 0.0
    sigma = wa - ism[1] - ism[0]
    lin, term = ism_reaching(sigma, prm)
    tmax = prm[pp.I_FT_ISM_TMAX]
    tau_s = max(-tmax, min(tmax, -ia * (lin + term)))
    # the design model's prediction of w_a under the nominal command, one tick on
    ism[0] += dt * (fa + (tau_act - ism[2]) / ia)
    ism[2] += dt / prm[md.I_TAU] * (tau_s - ism[2])
    tel[0] = sigma
    tel[1] = tau_s
    tel[2] = -ia * term
    return tau_s
