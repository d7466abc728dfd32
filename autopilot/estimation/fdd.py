"""Fault detection and diagnosis of a lost rotor (paper sec. 3.3, eq. 60-61).

The paper computes the loss of effectiveness l_i = 1 - f_i_est / (b w_i^2)
with f_est = M^-1 u_est (M the mixer of eq. 2, u_est = (uf, tp, tq, tr)
estimated from measured accelerations; see NOTES.md for reading the garbled
matrix A as M diag(b w_i^2)).  A plain inverse multiplies the yaw-torque
estimate by 1/(4 d) = 52 and the thrust estimate by 1/4: with the sensor noise
of this project (body rates 0.01 rad/s, velocity 0.05 m/s) that buries a lost
rotor in noise for tens of milliseconds.  We therefore estimate u_est only in
the two channels that see a lost rotor clearly, the roll and pitch torques,
and solve eq. 60 under the single-fault hypothesis (one l_i non-zero), which
is the least-squares solution of eq. 60 restricted to those channels:

    rotor 1: l_1 =  r_q / (l f_1)      rotor 3: l_3 = -r_q / (l f_3)
    rotor 2: l_2 =  r_p / (l f_2)      rotor 4: l_4 = -r_p / (l f_4)

where (r_p, r_q) is the torque residual (estimated minus predicted from the
ESC-reported rotor speeds with all rotors healthy, N m) and f_i = b w_i^2.

Torque residual: a steady-state Kalman filter per body axis on the state
(omega, d), omega' = model(omega, tau(w_meas)) + d, measuring omega; the
residual torque is J d minus a slow baseline (time constant FDD_BASE_TC) that
absorbs model error and steady disturbances, frozen while a fault is pending.

Decision: rotor i is declared lost when l_i is the largest, exceeds
FDD_THRESH, its thrust f_i exceeds FDD_F_MIN, the cross-axis residual is
below FDD_ISO times the fault-axis residual, for FDD_PERSIST consecutive
samples.  The decision is latched.
"""
import numpy as np
from numba import njit

from .. import model as md
from .. import params as pp

# layout of the FDD state vector (float64)
F_OM = 0        # 3: rate estimate [rad/s]
F_D = 3         # 3: disturbance estimate [rad/s^2]
F_BASE = 6      # 3: slow baseline of the torque residual [N m]
F_COUNT = 9     # consecutive samples above threshold
F_CAND = 10     # candidate rotor (1..4) or 0
F_LOST = 11     # latched lost rotor (1..4) or 0
F_INIT = 12     # 1 once initialised
F_RES = 13      # 3: torque residual [N m] (telemetry)
F_LOE = 16      # 4: l_1..l_4
F_N = 20
# work area of detect: ones (4), healthy wrench (4), model acceleration (3), rotor thrusts (4),
# inertia (3)
FDD_WORK_N = 18


def kalman_gains(dt, rate_sigma, dist_sigma_nm, inertia):
    """Steady-state Kalman gains (L_omega, L_d) per axis for x = (omega, d).

    Model: omega+ = omega + dt (a + d), d+ = d + w, w ~ N(0, (dist_sigma/I)^2);
    y = omega + v, v ~ N(0, rate_sigma^2).  Returns an array (3, 2).
    """
    from scipy.linalg import solve_discrete_are

    out = np.zeros((3, 2))
    A = np.array([[1.0, dt], [0.0, 1.0]])
    C = np.array([[1.0, 0.0]])
    for ax in range(3):
        qd = (dist_sigma_nm / inertia[ax]) ** 2
        Q = np.diag([1e-12, qd])
        R = np.array([[rate_sigma ** 2]])
        P = solve_discrete_are(A.T, C.T, Q, R)
        L = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
        out[ax] = L[:, 0]
    return out


@njit(cache=True)
def fdd_reset(st):
    for i in range(F_N):
        st[i] = 0.0


@njit(cache=True)
def fdd_step(st, omega_meas, acc_model, gains, inertia, f_rotor, arm, dt,
             judge, thresh, persist, f_min, iso, base_tc):
    """One FDD sample.

    omega_meas (3) [rad/s]; acc_model (3) [rad/s^2] nominal p', q', r' with all
    rotors healthy at the measured speeds; gains (3, 2) from kalman_gains;
    inertia (3) nominal [kg m^2]; f_rotor (4) [N] = b w_meas^2; arm l [m];
    judge: False while on the ground (estimates run, no decision).
    Returns the lost rotor (1..4) once declared, else 0.
    """
    if st[F_INIT] == 0.0:
        for ax in range(3):
            st[F_OM + ax] = omega_meas[ax]
            st[F_D + ax] = 0.0
            st[F_BASE + ax] = 0.0
        st[F_INIT] = 1.0
    for ax in range(3):
        pred = st[F_OM + ax] + dt * (acc_model[ax] + st[F_D + ax])
        innov = omega_meas[ax] - pred
        st[F_OM + ax] = pred + gains[ax, 0] * innov
        st[F_D + ax] = st[F_D + ax] + gains[ax, 1] * innov
        st[F_RES + ax] = inertia[ax] * st[F_D + ax] - st[F_BASE + ax]
    rp = st[F_RES + 0]
    rq = st[F_RES + 1]
    # single-fault least squares of eq. 60 in the roll/pitch channels
    for i in range(4):
        st[F_LOE + i] = 0.0
    if f_rotor[0] > 1e-6:
        st[F_LOE + 0] = rq / (arm * f_rotor[0])
    if f_rotor[1] > 1e-6:
        st[F_LOE + 1] = rp / (arm * f_rotor[1])
    if f_rotor[2] > 1e-6:
        st[F_LOE + 2] = -rq / (arm * f_rotor[2])
    if f_rotor[3] > 1e-6:
        st[F_LOE + 3] = -rp / (arm * f_rotor[3])
    best = 0
    for i in range(1, 4):
        if st[F_LOE + i] > st[F_LOE + best]:
            best = i
    lbest = st[F_LOE + best]
    on_axis = abs(rq) if (best == 0 or best == 2) else abs(rp)
    cross = abs(rp) if (best == 0 or best == 2) else abs(rq)
    ok = (judge and lbest > thresh and f_rotor[best] > f_min and cross < iso * on_axis)
    if st[F_LOST] == 0.0:
        if ok:
            if st[F_CAND] == best + 1:
                st[F_COUNT] += 1.0
            else:
                st[F_CAND] = best + 1
                st[F_COUNT] = 1.0
            if st[F_COUNT] >= persist:
                st[F_LOST] = best + 1
        else:
            st[F_COUNT] = 0.0
            st[F_CAND] = 0.0
    # the baseline follows slowly, and only while nothing is pending
    if st[F_LOST] == 0.0 and lbest < 0.5 * thresh:
        k = dt / base_tc
        if k > 1.0:
            k = 1.0
        for ax in range(3):
            st[F_BASE + ax] += k * (inertia[ax] * st[F_D + ax] - st[F_BASE + ax])
    return int(st[F_LOST])


@njit(cache=True, inline="always")
def detect(st, w_meas, omega_meas, gains, inertia_nom, s_est, judge, prm, dt, work):
    """One FDD sample (fdd_step) on the ESC-reported rotor speeds w_meas (4) [rad/s] and the
    measured body rates omega_meas (3) [rad/s]; returns the lost rotor (1..4) once declared.

    The residual is taken against the nominal model of eq. 1 with all four rotors healthy,
    its inertia scaled by s_est (the fault-free estimate, 1 before it is ready), and
    converted to torque with the same inertia, so that an inertia error does not show up
    as a torque residual. work: FDD_WORK_N floats.
    """
    b = prm[md.I_B]
    ones = work[0:4]
    for i in range(4):
        ones[i] = 1.0
    wr_h = work[4:8]
    md.rotor_wrench(w_meas, ones, prm, wr_h)
    acc_h = work[8:11]
    fr = work[11:15]
    for i in range(4):
        fr[i] = b * w_meas[i] * w_meas[i]
    inertia = work[15:18]
    for k in range(3):
        inertia[k] = inertia_nom[k] * s_est
    md.body_rate_accel_scaled(omega_meas[0], omega_meas[1], omega_meas[2], wr_h[1], wr_h[2], wr_h[3],
                              prm, s_est, acc_h)
    return fdd_step(st, omega_meas, acc_h, gains, inertia, fr, prm[md.I_L], dt, judge,
                    prm[pp.I_FDD_THRESH], prm[pp.I_FDD_PERSIST], prm[pp.I_FDD_F_MIN],
                    prm[pp.I_FDD_ISO], prm[pp.I_FDD_BASE_TC])
