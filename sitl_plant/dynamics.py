"""Rigid-body dynamics of the quadrotor: paper eq. 1 (body), eq. 2 (mixer), eq. 3 (thrust).

Pure numba kernels on float64 arrays; no I/O, no clock, no randomness.

Frames (the paper's, z up):
  * world frame {E}: x, y horizontal, z up; gravity is -g along z. Ground is z = 0.
  * body frame {B}: x_b forward (towards rotor 1), y_b left (towards rotor 4), z_b up
    along the thrust. Rotors sit on a '+': rotor 1 at +x_b, rotor 2 at -y_b, rotor 3 at
    -x_b, rotor 4 at +y_b (this is what the signs of eq. 2 imply).
  * attitude: ZYX Euler angles (phi roll, theta pitch, psi yaw), R = Rz(psi) Ry(theta) Rx(phi)
    maps body to world; the thrust direction is the third column of R.

Body state vector (12 floats, index constants ``S_*``)::

    [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]
     m  m  m  m/s m/s m/s rad  rad    rad  rad/s (body rates about x_b, y_b, z_b)

Wrench vector (4 floats, index constants ``U_*``): [u_f (N), tau_p, tau_q, tau_r (N m)].

Mixer, eq. 2 (columns per rotor, f_i in newtons)::

    u_f   = f1 + f2 + f3 + f4
    tau_p = l (f4 - f2)
    tau_q = l (f3 - f1)
    tau_r = d (f1 - f2 + f3 - f4)

Thrust, eq. 3 with a fault: f_i = eff_i b w_i^2, eff_i in [0, 1]; eff_i = 0 means the
propeller is gone: no thrust and (since the yaw torque is d f_i) no yaw torque either.

Singularity: eq. 1 uses Euler angles and psi_dot = (q sin phi + r cos phi) / cos theta is
singular at |theta| = 90 deg. The kernel floors |cos theta| at ``COS_THETA_FLOOR`` so the
numbers stay finite, but the model is not meaningful there (documented limitation).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .airframe import P_B, P_D, P_G, P_IXX, P_IYY, P_IZZ, P_KR, P_KT, P_L, P_M

N_STATE = 12
S_X, S_Y, S_Z, S_VX, S_VY, S_VZ, S_PHI, S_THETA, S_PSI, S_P, S_Q, S_R = range(12)

N_WRENCH = 4
U_F, U_TP, U_TQ, U_TR = range(4)

N_ROTORS = 4

COS_THETA_FLOOR = 1e-9


def mixer_matrix(l: float, d: float) -> np.ndarray:
    """Eq. 2 as a 4x4 matrix M: [u_f, tau_p, tau_q, tau_r] = M @ [f1, f2, f3, f4]."""
    return np.array([[1.0, 1.0, 1.0, 1.0],
                     [0.0, -l, 0.0, l],
                     [-l, 0.0, l, 0.0],
                     [d, -d, d, -d]], dtype=np.float64)


@numba.njit(cache=True)
def rotor_thrusts(rotor_w, eff, b, out):
    """Eq. 3 with faults: out[i] = eff[i] * b * rotor_w[i]^2 (N). rotor_w in rad/s."""
    for i in range(4):
        out[i] = eff[i] * b * rotor_w[i] * rotor_w[i]


@numba.njit(cache=True)
def mix(f, l, d, out):
    """Eq. 2: rotor thrusts f (4, N) -> wrench out = [u_f (N), tau_p, tau_q, tau_r (N m)]."""
    out[0] = f[0] + f[1] + f[2] + f[3]
    out[1] = l * (f[3] - f[1])
    out[2] = l * (f[2] - f[0])
    out[3] = d * (f[0] - f[1] + f[2] - f[3])


@numba.njit(cache=True)
def rotor_wrench(rotor_w, eff, params, out):
    """Wrench [u_f, tau_p, tau_q, tau_r] produced by rotor speeds (rad/s) and effectiveness."""
    b = params[P_B]
    l = params[P_L]
    d = params[P_D]
    f0 = eff[0] * b * rotor_w[0] * rotor_w[0]
    f1 = eff[1] * b * rotor_w[1] * rotor_w[1]
    f2 = eff[2] * b * rotor_w[2] * rotor_w[2]
    f3 = eff[3] * b * rotor_w[3] * rotor_w[3]
    out[0] = f0 + f1 + f2 + f3
    out[1] = l * (f3 - f1)
    out[2] = l * (f2 - f0)
    out[3] = d * (f0 - f1 + f2 - f3)


@numba.njit(cache=True)
def body_derivative(state, wrench, wind_force, dist_torque, params, out):
    """Eq. 1: time derivative of the 12-state ``state`` into ``out``.

    state:       [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r] (m, m/s, rad, rad/s)
    wrench:      [u_f (N), tau_p, tau_q, tau_r (N m, body)] from the rotors (eq. 2)
    wind_force:  [F_dx, F_dy, F_dz] (N, world frame)
    dist_torque: [dd_p, dd_q, dd_r] (N m, body frame) = the paper's Delta d
    params:      Airframe.as_array()
    """
    m = params[P_M]
    g = params[P_G]
    kt = params[P_KT]
    kr = params[P_KR]
    ixx = params[P_IXX]
    iyy = params[P_IYY]
    izz = params[P_IZZ]

    vx = state[3]
    vy = state[4]
    vz = state[5]
    phi = state[6]
    theta = state[7]
    psi = state[8]
    p = state[9]
    q = state[10]
    r = state[11]

    cphi = math.cos(phi)
    sphi = math.sin(phi)
    cth = math.cos(theta)
    sth = math.sin(theta)
    cpsi = math.cos(psi)
    spsi = math.sin(psi)
    if abs(cth) < COS_THETA_FLOOR:
        cth = COS_THETA_FLOOR if cth >= 0.0 else -COS_THETA_FLOOR
    tth = sth / cth

    uf = wrench[0]
    out[0] = vx
    out[1] = vy
    out[2] = vz
    out[3] = ((cphi * cpsi * sth + sphi * spsi) * uf - kt * vx + wind_force[0]) / m
    out[4] = ((cphi * sth * spsi - cpsi * sphi) * uf - kt * vy + wind_force[1]) / m
    out[5] = ((cth * cphi) * uf - m * g - kt * vz + wind_force[2]) / m
    out[6] = p + q * sphi * tth + r * cphi * tth
    out[7] = q * cphi - r * sphi
    out[8] = (q * sphi + r * cphi) / cth
    out[9] = (-kr * p - q * r * (izz - iyy) + wrench[1] + dist_torque[0]) / ixx
    out[10] = (-kr * q - p * r * (ixx - izz) + wrench[2] + dist_torque[1]) / iyy
    out[11] = (-kr * r - p * q * (iyy - ixx) + wrench[3] + dist_torque[2]) / izz


def rotation_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """R = Rz(psi) Ry(theta) Rx(phi), body -> world (paper frame, z up)."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    return np.array([
        [cpsi * cth, cpsi * sth * sphi - spsi * cphi, cpsi * sth * cphi + spsi * sphi],
        [spsi * cth, spsi * sth * sphi + cpsi * cphi, spsi * sth * cphi - cpsi * sphi],
        [-sth, cth * sphi, cth * cphi],
    ])
