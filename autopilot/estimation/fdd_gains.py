"""Steady-state gains of the FDD's channel filters (estimation/fdd.py, docs/fdd.md): set up once
per parameter change, off the control loop."""
import numpy as np

N_CH = 4            # channels p, q, r [rad/s], v_z [m/s]


def kalman_gains(dt, rate_sigma, vel_sigma, dist_sigma_nm, dist_sigma_n, inertia, mass):
    """Steady-state Kalman gains and innovation variance per channel, an array (4, 3) of
    (L_x, L_d, S): channels p, q, r (rate noise rate_sigma [rad/s], process noise of d
    dist_sigma_nm / I [rad/s^2] per sample, inertia (3) [kg m^2]) and v_z (vel_sigma [m/s],
    dist_sigma_n / mass [m/s^2] per sample, mass [kg]); the model of the module doc.
    """
    from scipy.linalg import solve_discrete_are

    out = np.zeros((N_CH, 3))
    A = np.array([[1.0, dt], [0.0, 1.0]])
    C = np.array([[1.0, 0.0]])
    for ch in range(N_CH):
        if ch < 3:
            qd, r = (dist_sigma_nm / inertia[ch]) ** 2, rate_sigma ** 2
        else:
            qd, r = (dist_sigma_n / mass) ** 2, vel_sigma ** 2
        Q = np.diag([1e-14, qd])
        R = np.array([[r]])
        P = solve_discrete_are(A.T, C.T, Q, R)
        S = float((C @ P @ C.T + R)[0, 0])
        L = P @ C.T / S
        out[ch] = (L[0, 0], L[1, 0], S)
    return out
