"""The autopilot's nominal model of the vehicle (paper eq. 1-3), frames as in the paper.

World frame: x, y horizontal, z up.  Body frame: z_b along the thrust.  Euler
angles ZYX (phi roll, theta pitch, psi yaw); R = Rz(psi) Ry(theta) Rx(phi).
Rotor columns of the mixer (eq. 2), per unit thrust f_i [N]:
f1 -> (uf, tp, tq, tr) = (1, 0, -l, d); f2 -> (1, -l, 0, -d);
f3 -> (1, 0, l, d); f4 -> (1, l, 0, -d).

This model is the autopilot's own: the plant keeps another one.  Parameters
come from the packed parameter array (see :mod:`autopilot.params`).
"""
import math

from numba import njit

from . import params as _pp

I_M = _pp.P["MDL_MASS"]
I_L = _pp.P["MDL_ARM"]
I_IXX = _pp.P["MDL_IXX"]
I_IYY = _pp.P["MDL_IYY"]
I_IZZ = _pp.P["MDL_IZZ"]
I_KT = _pp.P["MDL_KT"]
I_KR = _pp.P["MDL_KR"]
I_B = _pp.P["MDL_B"]
I_D = _pp.P["MDL_D"]
I_G = _pp.P["MDL_G"]
I_WMIN = _pp.P["MDL_W_MIN"]
I_WMAX = _pp.P["MDL_W_MAX"]
I_TAU = _pp.P["MDL_TAU"]

# Mixer columns (eq. 2): sign of l in tp, tq and of d in tr for each rotor.
TP_SIGN = (0.0, -1.0, 0.0, 1.0)
TQ_SIGN = (-1.0, 0.0, 1.0, 0.0)
TR_SIGN = (1.0, -1.0, 1.0, -1.0)


@njit(cache=True)
def thrust_dir(phi, theta, psi, out):
    """Third column of R (world frame unit vector of the body z axis), eq. 1."""
    cphi = math.cos(phi); sphi = math.sin(phi)
    cth = math.cos(theta); sth = math.sin(theta)
    cpsi = math.cos(psi); spsi = math.sin(psi)
    out[0] = cphi * cpsi * sth + sphi * spsi
    out[1] = cphi * sth * spsi - cpsi * sphi
    out[2] = cth * cphi


@njit(cache=True)
def world_to_body(phi, theta, psi, v, out):
    """out = R^T v (world-frame vector seen in body axes)."""
    cphi = math.cos(phi); sphi = math.sin(phi)
    cth = math.cos(theta); sth = math.sin(theta)
    cpsi = math.cos(psi); spsi = math.sin(psi)
    # rows of R^T are the columns of R
    out[0] = cth * cpsi * v[0] + cth * spsi * v[1] - sth * v[2]
    out[1] = ((sphi * sth * cpsi - cphi * spsi) * v[0]
              + (sphi * sth * spsi + cphi * cpsi) * v[1] + sphi * cth * v[2])
    out[2] = ((cphi * sth * cpsi + sphi * spsi) * v[0]
              + (cphi * sth * spsi - sphi * cpsi) * v[1] + cphi * cth * v[2])


@njit(cache=True)
def rotor_wrench(w, alive, prm, out):
    """(uf, tp, tq, tr) [N, N m] of rotor speeds w [rad/s] (eq. 2-3), nominal b, l, d.

    ``alive[i]`` is 1.0 for a rotor believed healthy, 0.0 for one judged lost.
    """
    b = prm[I_B]; l = prm[I_L]; d = prm[I_D]
    uf = 0.0; tp = 0.0; tq = 0.0; tr = 0.0
    for i in range(4):
        f = b * w[i] * w[i] * alive[i]
        uf += f
        tp += TP_SIGN[i] * l * f
        tq += TQ_SIGN[i] * l * f
        tr += TR_SIGN[i] * d * f
    out[0] = uf; out[1] = tp; out[2] = tq; out[3] = tr


@njit(cache=True, inline="always")
def applied_wrench(w, eul, lost, prm, alive, wrench, thrust):
    """The wrench (uf, tp, tq, tr) [N, N m] of the ESC-reported rotor speeds w [rad/s] with
    the rotor judged lost (1..4; 0 none) left out, and the world thrust vector (R e_z) uf [N]
    at the Euler angles eul, in wrench (4) and thrust (3); alive (4) is filled (rotor_wrench).
    """
    for i in range(4):
        alive[i] = 1.0
    if lost != 0:
        alive[lost - 1] = 0.0
    rotor_wrench(w, alive, prm, wrench)
    thrust_dir(eul[0], eul[1], eul[2], thrust)
    for k in range(3):
        thrust[k] *= wrench[0]


@njit(cache=True)
def body_rate_accel(p, q, r, tp, tq, tr, prm, out):
    """Nominal (p', q', r') [rad/s^2] from eq. 1 for torques (tp, tq, tr) [N m]."""
    ixx = prm[I_IXX]; iyy = prm[I_IYY]; izz = prm[I_IZZ]; kr = prm[I_KR]
    out[0] = (-kr * p - q * r * (izz - iyy) + tp) / ixx
    out[1] = (-kr * q - p * r * (ixx - izz) + tq) / iyy
    out[2] = (-kr * r - p * q * (iyy - ixx) + tr) / izz


@njit(cache=True)
def body_rate_accel_j(p, q, r, tp, tq, tr, inertia, kr, out):
    """(p', q', r') [rad/s^2] from eq. 1 for torques (tp, tq, tr) [N m] with the inertia
    (Ixx, Iyy, Izz) [kg m^2] and the rotational drag kr [N m s] given."""
    ixx = inertia[0]; iyy = inertia[1]; izz = inertia[2]
    out[0] = (-kr * p - q * r * (izz - iyy) + tp) / ixx
    out[1] = (-kr * q - p * r * (ixx - izz) + tq) / iyy
    out[2] = (-kr * r - p * q * (iyy - ixx) + tr) / izz


@njit(cache=True)
def body_rate_accel_scaled(p, q, r, tp, tq, tr, prm, s, out):
    """As body_rate_accel with every inertia multiplied by s (an estimated inertia scale)."""
    ixx = prm[I_IXX] * s; iyy = prm[I_IYY] * s; izz = prm[I_IZZ] * s; kr = prm[I_KR]
    out[0] = (-kr * p - q * r * (izz - iyy) + tp) / ixx
    out[1] = (-kr * q - p * r * (ixx - izz) + tq) / iyy
    out[2] = (-kr * r - p * q * (iyy - ixx) + tr) / izz


@njit(cache=True)
def euler_rates(phi, theta, p, q, r, out):
    """(phi', theta', psi') from body rates, eq. 1 (last three rows)."""
    sphi = math.sin(phi); cphi = math.cos(phi)
    cth = math.cos(theta); tth = math.tan(theta)
    out[0] = p + q * sphi * tth + r * cphi * tth
    out[1] = q * cphi - r * sphi
    out[2] = (q * sphi + r * cphi) / cth


@njit(cache=True)
def euler_accel_drift(phi, theta, p, q, r, eul_dot, out):
    """W'(eta) omega: the part of eta'' that does not depend on omega' (derivative of eq. 1's kinematics)."""
    sphi = math.sin(phi); cphi = math.cos(phi)
    cth = math.cos(theta); sth = math.sin(theta); tth = sth / cth
    a = q * sphi + r * cphi
    bq = q * cphi - r * sphi
    out[0] = tth * bq * eul_dot[0] + a * eul_dot[1] / (cth * cth)
    out[1] = -a * eul_dot[0]
    out[2] = bq * eul_dot[0] / cth + a * sth * eul_dot[1] / (cth * cth)


@njit(cache=True)
def body_accel_from_euler(phi, theta, eul_acc_minus_drift, out):
    """omega' = W^-1 (eta'' - W' omega)."""
    sphi = math.sin(phi); cphi = math.cos(phi)
    cth = math.cos(theta); sth = math.sin(theta)
    a0 = eul_acc_minus_drift[0]; a1 = eul_acc_minus_drift[1]; a2 = eul_acc_minus_drift[2]
    out[0] = a0 - sth * a2
    out[1] = cphi * a1 + sphi * cth * a2
    out[2] = -sphi * a1 + cphi * cth * a2
