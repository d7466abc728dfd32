"""Nonsingular terminal sliding mode on the reduced attitude (CTL_FT_LAW = 3), scheduled on the
measured spin (docs/fault_tolerant_law.md).

Yaw is given up; the two-sided pair sets the collective thrust and one body torque (the
pair's axis), the rotor opposite the lost one idles (laws/fault_tolerant.py pair_layout,
ft_idle_rotor).  With n the desired thrust direction (world, from ft_outer) and
n_B = R^T n, the reduced-attitude model of laws/fault_tolerant.py (spin r, body rates p, q,
drag kr, inertia I, inner-loop disturbance g [rad/s^2]) is written here in one canonical
frame, the pair on pitch and r > 0 after the spin-up (rotor 2 or 4 lost).  Rotors 1 and 3
(pair on roll, r < 0) are its mirror image x <-> y, an improper reflection, so angular
rates, torques and disturbances change sign: (n_x, n_y, p, q, r, tau) ->
(n_y, n_x, -q, -p, -r, -tau), I_xx <-> I_yy (ntsmc_canonical).  Canonically

    n_x' = r n_y - q           n_y' = p - r n_x
    p' = -(kr/Ixx) p - w1 q + g_p,    w1 = (Izz - Iyy) r / Ixx
    q' = -(kr/Iyy) q - w2 p + g_q + tau_act / Iyy,    w2 = (Ixx - Izz) r / Iyy.

Output (relative degree two from the pair torque): the errors e = xi - xi* from the
least-tilt equilibrium under the filtered disturbance (ft_disturbance_equilibrium, zero
when FT_G_EQ = 0 or for pure NTSMC), and

    y = cos(a) e_nx + sin(a) e_ny + c e_p        [rad; c in s]

with (a, c) scheduled on the measured spin (FT_NT_R, FT_NT_A, FT_NT_C; at r = 0 y = e_nx,
the tilt about the actuated axis, the only one the pair moves before the spin couples the
axes).  The rows were chosen by hand on the nominal model; what makes them a design is that
the output's zero dynamics (the motion left once y = 0, two zeros) are stable over the whole
error set with no estimate: worst real part -0.17 ... -0.29 1/s at every row over 200 draws
of inertia x(1 +- 0.7) x(1 +- 0.1) per axis and kr x(1 +- 0.7), -0.8 ... -1.1 1/s nominal
(tests/autopilot/test_ft_ntsmc.py; inner loop only, the whole loop is not proven).
Then y' = C1 e and y'' = f(e) + b (tau_act - tau*), b = -(cos a + c w1)
/ Iyy, from the model with the design inertia (FT_I_DESIGN) and drag (FT_NT_KR).

Nonsingular terminal surface (as eq. 17 and 47), with odd p, q, 1 < p/q < 2:

    s = y + (1/beta) y'^(p/q)                                        [rad]

and the paper's reaching law (eq. 18: equivalent control + switching on s, the switching
gain growing with the disturbance estimate) with eq. 68 smoothing, in the surface's units
(FT_NT_EPS [rad], FT_NT_ALPHA [1/rad]), plus a linear reaching term:

    y''_cmd = -beta (q/p) y'^(2-p/q) - k_s s - (M + Mbar |g_hat|) sgmf(s)
    tau_des = tau* + (y''_cmd - f(e)) / b,   tau* = tau_eq - Iyy g_q (actuated-axis estimate)

The first and third terms of y''_cmd are the terminal terms (their torque is reported as
``tau_terminal``).  The pair's rotor lag (eq. 4, MDL_TAU) is shortened by a lead on the
internal torque model: tau_cmd = tau_des + FT_NT_LEAD (tau_des - tau_act).  A rate guard
on the actuated axis (FT_NT_W_MAX, FT_NT_W_GUARD) keeps the law from spinning the vehicle up about
its own tilt axis.  Pure: arrays and values in, values out.
"""
import math

import numpy as np
from numba import njit

from .. import model as md
from .. import params as pp
from .fault_tolerant import ft_disturbance_equilibrium, pair_layout
from .odd import opow, sgmf

NTSMC_WORK_N = 12           # work of ntsmc_inner
NTSMC_TEL_N = 4             # what ntsmc_inner reports: s [rad], y [rad], tau_terminal, tau_cmd [N m]

# The output's schedule on the canonical spin r [rad/s] (docs/fault_tolerant_law.md): angle
# a [rad] and rate weight c [s]; linear in between, held beyond the last row.
FT_NT_R = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 13.0])
FT_NT_A = np.radians(np.array([-30.0, -30.0, -10.0, -10.0, -5.0, -5.0, -5.0, 0.0, 0.0, 0.0]))
FT_NT_C = np.array([-0.9, -0.9, -0.45, -0.35, -0.28, -0.17, -0.14, -0.085, -0.067, -0.042])


@njit(cache=True)
def ntsmc_schedule(r, r_on):
    """(a [rad], c [s]) of the output y at canonical spin r [rad/s]: the table, faded to
    (0, 0) (y = e_nx) below r_on [rad/s] in proportion to r (zero for r <= 0)."""
    n = FT_NT_R.shape[0]
    if r <= FT_NT_R[0]:
        a = FT_NT_A[0]; c = FT_NT_C[0]
    elif r >= FT_NT_R[n - 1]:
        a = FT_NT_A[n - 1]; c = FT_NT_C[n - 1]
    else:
        i = 0
        while FT_NT_R[i + 1] < r:
            i += 1
        w = (r - FT_NT_R[i]) / (FT_NT_R[i + 1] - FT_NT_R[i])
        a = (1.0 - w) * FT_NT_A[i] + w * FT_NT_A[i + 1]; c = (1.0 - w) * FT_NT_C[i] + w * FT_NT_C[i + 1]
    fade = 1.0
    if r_on > 0.0:
        fade = min(1.0, max(0.0, r / r_on))
    return fade * a, fade * c


@njit(cache=True)
def ntsmc_output(r, a, c, ax, w1, w2, ay, iy, e, dtau):
    """(y, y', f, b) of the output y = cos(a) e0 + sin(a) e1 + c e2 on the canonical model.

    e (4): errors (n_x, n_y, p, q) [rad, rad, rad/s, rad/s]; ax = kr/Ixx, ay = kr/Iyy [1/s];
    w1, w2 the gyroscopic terms [1/s]; iy = Iyy [kg m^2]; dtau = tau_act - tau* [N m].
    y'' = f + b dtau (f in rad/s^2, b in 1/(kg m^2)).
    """
    ca = math.cos(a); sa = math.sin(a)
    y = ca * e[0] + sa * e[1] + c * e[2]
    g2 = sa - c * ax                 # weight of e_p in y'
    g3 = -(ca + c * w1)              # weight of e_q in y'
    yd = -r * sa * e[0] + r * ca * e[1] + g2 * e[2] + g3 * e[3]
    d0 = r * e[1] - e[3]
    d1 = e[2] - r * e[0]
    d2 = -ax * e[2] - w1 * e[3]
    d3 = -ay * e[3] - w2 * e[2]
    f = -r * sa * d0 + r * ca * d1 + g2 * d2 + g3 * d3
    b = g3 / iy
    return y, yd, f, b


@njit(cache=True)
def ntsmc_reaching(y, yd, g_norm, prm):
    """The terminal surface s and the commanded y'' of the reaching law (module docstring).

    Returns (s [rad], y''_cmd [rad/s^2], its terminal part [rad/s^2]).  g_norm: |g_hat|
    [rad/s^2], the disturbance the switching gain grows with (FT_NT_MBAR, eq. 18).
    """
    ratio = prm[pp.I_FT_NT_P] / prm[pp.I_FT_NT_Q]
    beta = prm[pp.I_FT_NT_BETA]
    s = y + opow(yd, ratio) / beta
    term = (-beta / ratio * opow(yd, 2.0 - ratio)
            - (prm[pp.I_FT_NT_M] + prm[pp.I_FT_NT_MBAR] * g_norm)
            * sgmf(s, prm[pp.I_FT_NT_ALPHA], prm[pp.I_FT_NT_EPS]))
    return s, term - prm[pp.I_FT_NT_KS] * s, term


@njit(cache=True, inline="always")
def ntsmc_canonical(axis, v0, v1, v2, v3):
    """A reduced-attitude 4-vector (n_x, n_y, p, q) in the canonical frame (pair on pitch):
    itself for axis 1, the mirror image (n_y, n_x, -q, -p) for axis 0 (pair on roll)."""
    if axis == 1:
        return v0, v1, v2, v3
    return v1, v0, -v3, -v2


@njit(cache=True)
def ntsmc_inner(t_vec, n_dot, eul, omega, tau_act, g_hat, g_eq, lost, kr_est, iscale, prm, work,
                kff_scale, tel):
    """The NTSMC reduced-attitude law -> (u_f [N], tau_cmd [N m] about the pair's axis).

    t_vec: required thrust per unit mass (world) from ft_outer; n_dot: rate of its direction
    (world, 1/s; the body rates that follow it are fed forward with FT_NDOT_K kff_scale);
    eul, omega measured [rad, rad/s]; tau_act: internal model of the pair torque [N m];
    g_hat (3): inner-loop disturbance estimate [rad/s^2] (zeros for pure NTSMC); g_eq (2):
    the filtered part left to the equilibrium (after the idle rotor's share); kr_est, iscale:
    the drag and inertia-scale estimates (used as FT_NT_KR and FT_I_DESIGN say).  work:
    NTSMC_WORK_N floats; tel (NTSMC_TEL_N): s, y, the terminal terms' torque and tau_cmd.
    """
    axis, pa, pb, idle = pair_layout(lost)
    m = prm[md.I_M]
    nb = work[0:3]
    md.world_to_body(eul[0], eul[1], eul[2], t_vec, nb)
    tn = math.sqrt(nb[0] * nb[0] + nb[1] * nb[1] + nb[2] * nb[2])
    b3z = math.cos(eul[0]) * math.cos(eul[1])
    uf = m * t_vec[2] / max(b3z, 0.5)          # vertical force first
    mb = work[3:6]
    md.world_to_body(eul[0], eul[1], eul[2], n_dot, mb)
    kff = prm[pp.I_FT_NDOT_K] * kff_scale
    s_i = iscale if prm[pp.I_FT_I_DESIGN] >= 1.0 else 1.0
    kr = kr_est if prm[pp.I_FT_NT_KR] > 0.0 else prm[md.I_KR]
    # canonical frame (pair on pitch): states, spin, inertia, disturbances, torque model
    x0, x1, x2, x3 = ntsmc_canonical(axis, nb[0] / tn, nb[1] / tn, omega[0] + kff * mb[1],
                                     omega[1] - kff * mb[0])
    g0, g1, gd2, gd3 = ntsmc_canonical(axis, 0.0, 0.0, g_hat[0], g_hat[1])
    q0, q1, gs2, gs3 = ntsmc_canonical(axis, 0.0, 0.0, g_eq[0], g_eq[1])
    if axis == 1:
        rc = omega[2]; ix = prm[md.I_IXX] * s_i; iy = prm[md.I_IYY] * s_i; ta = tau_act
    else:
        rc = -omega[2]; ix = prm[md.I_IYY] * s_i; iy = prm[md.I_IXX] * s_i; ta = -tau_act
    iz = prm[md.I_IZZ] * s_i
    # least-tilt equilibrium under the filtered disturbance, and the actuated axis' own
    xs = work[6:11]
    tau_star = 0.0
    if prm[pp.I_FT_G_EQ] > 0.0:
        tau_star = ft_disturbance_equilibrium(rc, 1, ix, iy, iz, kr, gs2, gs3, prm[pp.I_FT_G_NMAX],
                                              prm[pp.I_FT_R_MIN], xs)
    else:
        for k in range(5):
            xs[k] = 0.0
    tau_star -= iy * gd3
    e = work[0:4]                               # nb is not needed any more
    e[0] = x0 - xs[0]; e[1] = x1 - xs[1]; e[2] = x2 - xs[2]; e[3] = x3 - xs[3]
    a, c = ntsmc_schedule(rc, prm[pp.I_FT_NT_R_ON])
    ax = kr / ix; ay = kr / iy
    w1 = (iz - iy) * rc / ix; w2 = (ix - iz) * rc / iy
    y, yd, f, b = ntsmc_output(rc, a, c, ax, w1, w2, ay, iy, e, ta - tau_star)
    gnorm = max(abs(g_hat[0]), abs(g_hat[1]))
    s, ydd, term = ntsmc_reaching(y, yd, gnorm, prm)
    tau_des = tau_star + (ydd - f) / b
    tau_cmd = tau_des + prm[pp.I_FT_NT_LEAD] * (tau_des - ta)
    # rate guard on the actuated axis (the measured rate, canonical)
    wa = omega[1] if axis == 1 else -omega[0]
    wmax = prm[pp.I_FT_NT_W_MAX]
    if wa > wmax:
        tau_cmd -= iy * prm[pp.I_FT_NT_W_GUARD] * (wa - wmax)
    elif wa < -wmax:
        tau_cmd -= iy * prm[pp.I_FT_NT_W_GUARD] * (wa + wmax)
    sgn = 1.0 if axis == 1 else -1.0
    tel[0] = s
    tel[1] = y
    tel[2] = sgn * term / b
    tel[3] = sgn * tau_cmd
    return uf, sgn * tau_cmd
