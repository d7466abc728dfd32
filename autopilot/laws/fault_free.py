"""Fault-free NTSMC (paper sec. 3.2): position outer loop, height, attitude.

Outer loop (eq. 30-31), per horizontal axis, e = x - x_d:
    S_O = e + (1/beta) (e')^(p/q)
    a_cmd = x_d'' - beta q/p (e')^(2-p/q) - (M_O + Mbar_O |F_hat|) sgmf(S_O) - k_s S_O - k_i int(e)
(the linear term k_s S_O and the integral are additions to the paper's
reaching law: a proportional reaching rate and an integral on the position
error that removes the steady offset left by the 70 % model error).  The
desired roll and pitch follow from the required thrust vector
m (a_cmd + g e_z) + kt v - F_hat by the exact inversion of eq. 1's thrust
direction at the measured yaw (eq. 31 is its small-angle form).

Height (eq. 54-55):
    S_z = e_z + (1/beta_z) (e_z')^(p_z/q_z)
    u_f = m / (cos phi cos theta) [g + kt z'/m + z_d'' - F_hat_z/m
          - beta_z q_z/p_z (e_z')^(2-p_z/q_z) - M_z sgmf(S_z) - k_s S_z - k_i int(e_z)]

Attitude (eq. 46-48) on eta = (phi, theta, psi) with eta' = W(eta) omega:
    S_IH = e_eta + (1/beta_H) (e_eta')^(p_H/q_H)
    eta''_cmd = eta_d'' - beta_H q_H/p_H (e_eta')^(2-p_H/q_H) - M_IH sgmf(S_IH) - k_s S_IH
    omega'_cmd = W^-1 (eta''_cmd - W' omega),
    tau = J (omega'_cmd - g_hat) + kr omega + omega x J omega.
The desired angles' first and second derivatives come from a second-order
command filter (natural frequency NT_CMD_WN, damping 1), not set to zero.
"""
import math

from numba import njit

from .. import model as md
from .. import params as pp
from .odd import clip, opow, sgmf, wrap_pi

CF_N = 4            # command filter state: phi_f, phi_f', theta_f, theta_f'
OUTER_N = 9         # outputs of outer_loop
ATT_WORK_N = 12     # work of attitude_loop
INT_LIM = 2.0       # clamp of the position-error integrals [m s]


@njit(cache=True)
def ntsmc_axis(e, ev, acc_d, beta, ratio, m_sw, k_s, alpha, eps):
    """Commanded second derivative for one NTSMC axis (eq. 30-31 / 47-48 / 54-55 form).

    e, ev: error and its derivative; acc_d: reference second derivative;
    ratio = p/q in (1, 2).  Returns (x''_cmd, S).
    """
    s = e + opow(ev, ratio) / beta
    acc = acc_d - beta / ratio * opow(ev, 2.0 - ratio) - m_sw * sgmf(s, alpha, eps) - k_s * s
    return acc, s


@njit(cache=True)
def outer_loop(pos, vel, ref, int_e, f_hat, psi, prm, out):
    """Position and height loops -> (phi_d, theta_d, u_f) in out[0:3].

    pos, vel (3) measured [m, m/s], ref (9) pos/vel/acc references,
    int_e (3) integral of the position error [m s], f_hat (3) wind estimate [N].
    Also writes out[3:6] = commanded acceleration and out[6:8] = S_O, out[8] = S_z.
    """
    m = prm[md.I_M]; g = prm[md.I_G]; kt = prm[md.I_KT]
    alpha = prm[pp.I_NT_SGM_ALPHA]; eps = prm[pp.I_NT_SGM_EPS]
    rxy = prm[pp.I_NT_XY_P] / prm[pp.I_NT_XY_Q]
    fmag = math.sqrt(f_hat[0] * f_hat[0] + f_hat[1] * f_hat[1])
    msw = prm[pp.I_NT_XY_M] + prm[pp.I_NT_XY_MBAR] * fmag
    a = out[3:6]
    for ax in range(2):
        acc, s = ntsmc_axis(pos[ax] - ref[ax], vel[ax] - ref[3 + ax], ref[6 + ax],
                            prm[pp.I_NT_XY_BETA], rxy, msw, prm[pp.I_NT_XY_KS], alpha, eps)
        a[ax] = acc - prm[pp.I_NT_XY_KI] * int_e[ax]
        out[6 + ax] = s
    rz = prm[pp.I_NT_Z_P] / prm[pp.I_NT_Z_Q]
    accz, sz = ntsmc_axis(pos[2] - ref[2], vel[2] - ref[5], ref[8], prm[pp.I_NT_Z_BETA], rz,
                          prm[pp.I_NT_Z_M], prm[pp.I_NT_Z_KS], alpha, eps)
    a[2] = accz - prm[pp.I_NT_Z_KI] * int_e[2]
    out[8] = sz
    # required thrust per unit mass, world frame
    tx = a[0] + (kt * vel[0] - f_hat[0]) / m
    ty = a[1] + (kt * vel[1] - f_hat[1]) / m
    tz = a[2] + g + (kt * vel[2] - f_hat[2]) / m
    if tz < 0.2 * g:
        tz = 0.2 * g
    # tilt limit
    h = math.sqrt(tx * tx + ty * ty)
    hmax = tz * math.tan(prm[pp.I_NT_TILT_MAX])
    if h > hmax:
        tx *= hmax / h
        ty *= hmax / h
    n = math.sqrt(tx * tx + ty * ty + tz * tz)
    nx = tx / n; ny = ty / n; nz = tz / n
    cps = math.cos(psi); sps = math.sin(psi)
    out[0] = math.asin(max(-1.0, min(1.0, sps * nx - cps * ny)))       # phi_d
    out[1] = math.atan2(cps * nx + sps * ny, nz)                        # theta_d
    out[2] = m * tz  # u_f before dividing by the measured cos(phi) cos(theta)


@njit(cache=True)
def attitude_loop(eul, omega, eul_d, eul_d_dot, eul_d_acc, g_hat, inertia, prm, tau_out, tmp):
    """Attitude NTSMC (eq. 46-48) -> body torques tau_out (3) [N m].

    eul (3) measured Euler angles [rad], omega (3) body rates [rad/s],
    eul_d / eul_d_dot / eul_d_acc: desired angles and their derivatives,
    g_hat (3) inner-loop disturbance estimate [rad/s^2] (zero for pure NTSMC), relative to
    the model with the inertia (Ixx, Iyy, Izz) [kg m^2] the law uses (J of eq. 48: the
    nominal one, or the on-line estimate, estimation/effectiveness.py law_inertia).
    tmp: scratch of length >= 12.
    """
    alpha = prm[pp.I_NT_SGM_ALPHA]; eps = prm[pp.I_NT_SGM_EPS]
    ratio = prm[pp.I_NT_ATT_P] / prm[pp.I_NT_ATT_Q]
    phi = eul[0]; th = eul[1]
    p = omega[0]; q = omega[1]; r = omega[2]
    ed = tmp[0:3]; drift = tmp[3:6]; acc = tmp[6:9]; wdot = tmp[9:12]
    md.euler_rates(phi, th, p, q, r, ed)
    md.euler_accel_drift(phi, th, p, q, r, ed, drift)
    for ax in range(3):
        if ax < 2:
            e = eul[ax] - eul_d[ax]
            beta = prm[pp.I_NT_ATT_BETA]; msw = prm[pp.I_NT_ATT_M]; ks = prm[pp.I_NT_ATT_KS]
        else:
            e = wrap_pi(eul[ax] - eul_d[ax])
            beta = prm[pp.I_NT_YAW_BETA]; msw = prm[pp.I_NT_YAW_M]; ks = prm[pp.I_NT_YAW_KS]
        a_ax, s = ntsmc_axis(e, ed[ax] - eul_d_dot[ax], eul_d_acc[ax], beta, ratio, msw, ks, alpha, eps)
        acc[ax] = a_ax - drift[ax]
    md.body_accel_from_euler(phi, th, acc, wdot)
    ixx = inertia[0]; iyy = inertia[1]; izz = inertia[2]; kr = prm[md.I_KR]
    tau_out[0] = ixx * (wdot[0] - g_hat[0]) + kr * p + q * r * (izz - iyy)
    tau_out[1] = iyy * (wdot[1] - g_hat[1]) + kr * q + p * r * (ixx - izz)
    tau_out[2] = izz * (wdot[2] - g_hat[2]) + kr * r + p * q * (iyy - ixx)


@njit(cache=True, inline="always")
def command_filter(cf, phi_d, theta_d, yaw_d, wn, dt, eul_cmd):
    """Second-order command filter (natural frequency wn [rad/s], damping 1) on the desired
    roll and pitch, one step of dt [s]; cf (CF_N) its state.

    eul_cmd (9): the filtered desired angles (phi, theta, yaw_d) [rad], their rates [rad/s]
    and accelerations [rad/s^2] (yaw: held, zero rate and acceleration), the honest
    derivatives the attitude surfaces need (eq. 46-48).
    """
    ph_acc = wn * wn * (phi_d - cf[0]) - 2.0 * wn * cf[1]
    th_acc = wn * wn * (theta_d - cf[2]) - 2.0 * wn * cf[3]
    cf[1] += ph_acc * dt; cf[0] += cf[1] * dt
    cf[3] += th_acc * dt; cf[2] += cf[3] * dt
    eul_cmd[0] = cf[0]; eul_cmd[1] = cf[2]; eul_cmd[2] = yaw_d
    eul_cmd[3] = cf[1]; eul_cmd[4] = cf[3]; eul_cmd[5] = 0.0
    eul_cmd[6] = ph_acc; eul_cmd[7] = th_acc; eul_cmd[8] = 0.0


@njit(cache=True, inline="always")
def command_filter_reset(cf, phi, theta):
    """The filter at rest on the measured roll and pitch [rad]."""
    for k in range(CF_N):
        cf[k] = 0.0
    cf[0] = phi; cf[2] = theta


@njit(cache=True, inline="always")
def inner_loop(eul, omega, eul_cmd, g_hat, inertia, uf_level, prm, tmp, wrench):
    """Attitude loop and thrust tilt compensation -> wrench (uf, tp, tq, tr) [N, N m].

    g_hat (3) [rad/s^2] relative to the model with the inertia (3) [kg m^2] (attitude_loop).
    eul_cmd (9) from command_filter; uf_level = outer_loop's out[2] (m t_z) [N], divided by
    the measured cos(phi) cos(theta) (at least 0.5); tmp: ATT_WORK_N floats.
    """
    tau = wrench[1:4]
    attitude_loop(eul, omega, eul_cmd[0:3], eul_cmd[3:6], eul_cmd[6:9], g_hat, inertia, prm, tau, tmp)
    cc = math.cos(eul[0]) * math.cos(eul[1])
    wrench[0] = uf_level / max(cc, 0.5)


@njit(cache=True, inline="always")
def integrate_error(int_e, pos, ref, inair, dt):
    """Anti-windup integral of the position error pos - ref[0:3] [m s]: clamped to
    +-INT_LIM, held at zero on the ground (the laws' integral terms, NT_*_KI and FT_KI*)."""
    for k in range(3):
        if inair:
            int_e[k] = clip(int_e[k] + (pos[k] - ref[k]) * dt, -INT_LIM, INT_LIM)
        else:
            int_e[k] = 0.0
