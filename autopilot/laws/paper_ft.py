"""The paper's fault-tolerant law (CTL_FT_LAW = 1), eq. 9-18, kept for comparison.

Inner loop on (z, phi, theta) with the three inputs (u_f, tau_other, tau_r) and the
eq. 30-31 outer loop (laws/fault_free.py outer_loop, with the command filter), implemented
with the fixes listed in docs/control.md (odd powers keep their sign, Euler rates rather
than body rates, filtered desired-angle derivatives).  It cannot hold position (see
docs/control.md and docs/fault_tolerant_law.md); the default law is laws/fault_tolerant.py.
The wrench it asks for is allocated by the exact three-rotor inverse
(laws/allocation.py allocate3).
"""
import math

import numpy as np
from numba import njit

from .. import model as md
from .. import params as pp
from .odd import opow, sgmf


@njit(cache=True, inline="always")
def paper_ft_step(pos, vel, eul, omega, ref, eul_cmd, g_hat, lost, prm, z_ref, out):
    """One tick of the paper's law: paper_ft_inner on the height reference (ref[2], ref[5],
    ref[8]) copied to z_ref (3) and the desired angles eul_cmd (9, laws/fault_free.py
    command_filter) -> the body wrench (u_f, tp, tq, tr) in out (4)."""
    z_ref[0] = ref[2]; z_ref[1] = ref[5]; z_ref[2] = ref[8]
    paper_ft_inner(pos, vel, eul, omega, z_ref, eul_cmd[0:3], eul_cmd[3:6], eul_cmd[6:9], g_hat, lost,
                   prm, out)


@njit(cache=True)
def paper_ft_inner(pos, vel, eul, omega, z_ref, eul_d, eul_d_dot, eul_d_acc, g_hat, lost, prm, out):
    """The paper's eq. 9-18 for a lost rotor (any of the four, the couplings of docs/paper_notes.md).

    Inputs u = (u_f, tau_free, tau_r), tau_free the torque of the two-sided
    pair (tq for rotors 2/4 lost, tp for 1/3); the torque about the other
    axis is coupled: +-(l/2)(u_f -+ tau_r/d).  Outputs the full body wrench
    (u_f, tp, tq, tr) in out[0:4].  eta'' = a0 + H u is affine in u; H and a0
    are evaluated from the model and H u = eta''_cmd is solved (eq. 18).
    """
    l = prm[md.I_L]; d = prm[md.I_D]; m = prm[md.I_M]; g = prm[md.I_G]; kt = prm[md.I_KT]
    alpha = prm[pp.I_NT_SGM_ALPHA]; eps = prm[pp.I_NT_SGM_EPS]
    beta = prm[pp.I_PFT_BETA]
    ratio = prm[pp.I_NT_ATT_P] / prm[pp.I_NT_ATT_Q]
    msw = prm[pp.I_PFT_M]
    phi = eul[0]; th = eul[1]
    p = omega[0]; q = omega[1]; r = omega[2]
    ed = np.empty(3); drift = np.empty(3); acc = np.empty(3)
    md.euler_rates(phi, th, p, q, r, ed)
    md.euler_accel_drift(phi, th, p, q, r, ed, drift)
    # desired (z'', phi'', theta'') by the NTSMC surfaces of eq. 17
    zr = z_ref
    ez = pos[2] - zr[0]; ezd = vel[2] - zr[1]
    cmd = np.empty(3)
    gmag = max(abs(g_hat[0]), abs(g_hat[1]))
    cmd[0], _s = _ntsmc(ez, ezd, zr[2], beta * 0.25, ratio, msw * 0.1, alpha, eps)
    for k in range(2):
        c, _s = _ntsmc(eul[k] - eul_d[k], ed[k] - eul_d_dot[k], eul_d_acc[k], beta, ratio,
                       msw + prm[pp.I_PFT_MBAR] * gmag, alpha, eps)
        cmd[1 + k] = c
    # affine map u -> (z'', phi'', theta'')
    H = np.zeros((3, 3)); a0 = np.zeros(3)
    wr = np.empty(4)
    for col in range(4):
        u0 = 1.0 if col == 1 else 0.0
        u1 = 1.0 if col == 2 else 0.0
        u2 = 1.0 if col == 3 else 0.0
        _paper_wrench(u0, u1, u2, lost, l, d, wr)
        md.body_rate_accel(p, q, r, wr[1], wr[2], wr[3], prm, acc)
        for k in range(3):
            acc[k] += g_hat[k]
        zacc = (math.cos(phi) * math.cos(th) * wr[0] - m * g - kt * vel[2]) / m
        phacc = (acc[0] + math.sin(phi) * math.tan(th) * acc[1] + math.cos(phi) * math.tan(th) * acc[2]
                 + drift[0])
        thacc = math.cos(phi) * acc[1] - math.sin(phi) * acc[2] + drift[1]
        if col == 0:
            a0[0] = zacc; a0[1] = phacc; a0[2] = thacc
        else:
            H[0, col - 1] = zacc - a0[0]
            H[1, col - 1] = phacc - a0[1]
            H[2, col - 1] = thacc - a0[2]
    rhs = cmd - a0
    u = np.linalg.solve(H, rhs)
    _paper_wrench(u[0], u[1], u[2], lost, l, d, wr)
    for k in range(4):
        out[k] = wr[k]


@njit(cache=True)
def _ntsmc(e, ev, acc_d, beta, ratio, m_sw, alpha, eps):
    s = e + opow(ev, ratio) / beta
    return acc_d - beta / ratio * opow(ev, 2.0 - ratio) - m_sw * sgmf(s, alpha, eps), s


@njit(cache=True)
def _paper_wrench(uf, tau_free, tr, lost, l, d, out):
    """(u_f, tp, tq, tr) from the paper's three inputs for the lost rotor (docs/paper_notes.md)."""
    out[0] = uf; out[3] = tr
    if lost == 2:
        out[1] = 0.5 * l * (uf - tr / d); out[2] = tau_free
    elif lost == 4:
        out[1] = -0.5 * l * (uf - tr / d); out[2] = tau_free
    elif lost == 1:
        out[2] = 0.5 * l * (uf + tr / d); out[1] = tau_free
    else:
        out[2] = -0.5 * l * (uf + tr / d); out[1] = tau_free
