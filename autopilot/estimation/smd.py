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
