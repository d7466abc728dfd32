"""Sliding mode differentiator (SMD) disturbance estimate, paper eq. 64 and 67.

Written as the super-twisting (Levant) observer on the velocity (or body-rate)
error that eq. 64 differentiates: with e = y_meas - y_hat,

    y_hat' = a_model + mu0 |e|^(1/2) sign(e) + z,     z' = mu1 sign(e),

and the disturbance estimate (acceleration units) is z.  For wind,
y = world velocity and F_hat = m z [N]; for the inner loop, y = body rates
and g_hat = z [rad/s^2].  Explicit Euler at the control rate, like a
discrete implementation on a flight computer.
"""
import math

from numba import njit

from .. import model as md
from .. import params as pp

SMD_ROWS = 6        # observers: world velocity (rows 0-2), body rates (rows 3-5); (y_hat, z) each


@njit(cache=True)
def sta_step(st, row, y_meas, a_model, mu0, mu1, dt):
    """One step of observer ``st[row] = (y_hat, z)``; returns the new z."""
    e = y_meas - st[row, 0]
    sg = 1.0 if e > 0.0 else (-1.0 if e < 0.0 else 0.0)
    st[row, 0] += dt * (a_model + mu0 * math.sqrt(abs(e)) * sg + st[row, 1])
    st[row, 1] += dt * mu1 * sg
    return st[row, 1]


@njit(cache=True)
def sta_reset(st, row, y):
    st[row, 0] = y
    st[row, 1] = 0.0


@njit(cache=True, inline="always")
def bank_reset(bank, meas):
    """Start the six observers (rows 0-2 world velocity, 3-5 body rates) on the
    measurement vector meas (16) with no disturbance."""
    for k in range(3):
        sta_reset(bank, k, meas[3 + k])
        sta_reset(bank, 3 + k, meas[9 + k])


@njit(cache=True, inline="always")
def wind_estimate(bank, meas, thrust, kappa, prm, dt, out):
    """Eq. 64: F_hat = m z [N] (world) in out (3), the observer on the velocity meas[3:6]
    [m/s] (meas: the core's measurement vector) with the model a = (kappa T - kt v) / m - g e_z
    (T: thrust (3) [N], world)."""
    m = prm[md.I_M]; g = prm[md.I_G]; kt = prm[md.I_KT]
    mu0 = prm[pp.I_SMD_MU0]; mu1 = prm[pp.I_SMD_MU1]
    for k in range(3):
        a_model = (kappa * thrust[k] - kt * meas[3 + k]) / m - (g if k == 2 else 0.0)
        out[k] = m * sta_step(bank, k, meas[3 + k], a_model, mu0, mu1, dt)


@njit(cache=True, inline="always")
def inner_estimate(bank, meas, wrench, prm, acc, dt, out):
    """Eq. 67: g_hat = z [rad/s^2] in out (3), the observer on the body rates meas[9:12] with
    the nominal model of eq. 1 at the applied torques wrench[1:4]; acc (3): work."""
    md.body_rate_accel(meas[9], meas[10], meas[11], wrench[1], wrench[2], wrench[3], prm, acc)
    imu0 = prm[pp.I_SMD_IMU0]; imu1 = prm[pp.I_SMD_IMU1]
    for k in range(3):
        out[k] = sta_step(bank, 3 + k, meas[9 + k], acc[k], imu0, imu1, dt)
