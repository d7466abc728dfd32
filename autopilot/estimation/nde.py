"""Nonlinear disturbance estimator (NDE), paper eq. 62-63 and 65-66.

Each measured signal s passes through the third-order linear filter of eq. 63

    x1' = x2,  x2' = x3,
    x3' = (s - x1) w2^2 w1 - (w2^2 + 2 zeta w2 w1) x2 - (2 zeta w2 + w1) x3,

whose states are the filtered signal and its first two derivatives
(characteristic polynomial (s + w1)(s^2 + 2 zeta w2 s + w2^2), unit DC gain).
The disturbance is what the model leaves unexplained (eq. 62, 65):
wind F_hat = m a_hat - T_hat + kt v_hat + m g e_z, with T_hat the filtered
world-frame thrust vector (the product (R e_z) u_f filtered as one signal, so
that both factors carry the same filter lag and no yaw angle is unwrapped);
inner-loop g_hat = omega'_hat - J^-1(-kr omega_hat - omega_hat x J omega_hat + tau_hat).

The control core runs a bank of twelve such filters (rows of a (NDE_ROWS, 3) array):
six for the wind (position or velocity, world thrust vector) and six for the inner loop
(body rates, applied torques); :func:`bank_reset`, :func:`bank_step`, then
:func:`wind_estimate` and :func:`inner_estimate` read the estimates from it.
"""
from numba import njit

from .. import model as md
from .. import params as pp

# rows of the filter bank (6 wind + 6 inner)
NDE_POS = 0       # 3 rows: x, y, z [m] (or vx, vy, vz [m/s] with NDE_SRC = 1)
NDE_THR = 3       # 3 rows: world thrust vector components [N]
NDE_OM = 6        # 3 rows: body rates p, q, r [rad/s]
NDE_TAU = 9       # 3 rows: applied torques tp, tq, tr [N m]
NDE_ROWS = 12


@njit(cache=True)
def _deriv(x1, x2, x3, s, w1, w2, zeta):
    return (x2, x3, (s - x1) * w2 * w2 * w1 - (w2 * w2 + 2.0 * zeta * w2 * w1) * x2
            - (2.0 * zeta * w2 + w1) * x3)


@njit(cache=True)
def filter_step(st, row, s, w1, w2, zeta, dt):
    """Advance filter ``st[row, 0:3]`` by dt [s] with the input s held (RK4)."""
    x1 = st[row, 0]; x2 = st[row, 1]; x3 = st[row, 2]
    a1, a2, a3 = _deriv(x1, x2, x3, s, w1, w2, zeta)
    b1, b2, b3 = _deriv(x1 + 0.5 * dt * a1, x2 + 0.5 * dt * a2, x3 + 0.5 * dt * a3, s, w1, w2, zeta)
    c1, c2, c3 = _deriv(x1 + 0.5 * dt * b1, x2 + 0.5 * dt * b2, x3 + 0.5 * dt * b3, s, w1, w2, zeta)
    d1, d2, d3 = _deriv(x1 + dt * c1, x2 + dt * c2, x3 + dt * c3, s, w1, w2, zeta)
    st[row, 0] = x1 + dt / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
    st[row, 1] = x2 + dt / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
    st[row, 2] = x3 + dt / 6.0 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)


@njit(cache=True)
def filter_reset(st, row, s):
    """Start filter ``row`` at rest on the value s."""
    st[row, 0] = s
    st[row, 1] = 0.0
    st[row, 2] = 0.0


@njit(cache=True, inline="always")
def bank_reset(bank, meas, thrust, wrench, vsrc):
    """Start every filter of the bank at rest on its signal.

    meas (16): the core's measurement vector; thrust (3) [N] world thrust vector; wrench (4):
    applied (uf, tp, tq, tr); vsrc: the wind rows filter the velocity (NDE_SRC = 1), not
    the position (whose filter then starts moving with the measured velocity).
    """
    for k in range(3):
        filter_reset(bank, NDE_POS + k, meas[3 + k] if vsrc else meas[k])
        filter_reset(bank, NDE_THR + k, thrust[k])
        filter_reset(bank, NDE_OM + k, meas[9 + k])
        filter_reset(bank, NDE_TAU + k, wrench[1 + k])
        if not vsrc:
            bank[NDE_POS + k, 1] = meas[3 + k]


@njit(cache=True, inline="always")
def bank_step(bank, meas, thrust, wrench, prm, vsrc, dt):
    """Advance every filter by dt [s]: wind rows with (NDE_W1, NDE_W2), inner rows with
    (NDE_IW1, NDE_IW2), both with NDE_ZETA (eq. 63 and 66)."""
    w1 = prm[pp.I_NDE_W1]; w2 = prm[pp.I_NDE_W2]; ze = prm[pp.I_NDE_ZETA]
    iw1 = prm[pp.I_NDE_IW1]; iw2 = prm[pp.I_NDE_IW2]
    for k in range(3):
        if vsrc:
            filter_step(bank, NDE_POS + k, meas[3 + k], w1, w2, ze, dt)
        else:
            filter_step(bank, NDE_POS + k, meas[k], w1, w2, ze, dt)
        filter_step(bank, NDE_THR + k, thrust[k], w1, w2, ze, dt)
        filter_step(bank, NDE_OM + k, meas[9 + k], iw1, iw2, ze, dt)
        filter_step(bank, NDE_TAU + k, wrench[1 + k], iw1, iw2, ze, dt)


@njit(cache=True, inline="always")
def wind_estimate(bank, kappa, prm, vsrc, out):
    """Eq. 62-63: F_hat = m a_hat - kappa T_hat + kt v_hat + m g e_z [N] (world) in out (3).

    kappa: the thrust scale (estimation/thrust_scale.py), so that F_hat is the external
    force and not the thrust-model error.
    """
    m = prm[md.I_M]; g = prm[md.I_G]; kt = prm[md.I_KT]
    for k in range(3):
        if vsrc:
            # s := v: the filtered velocity and its derivative (one differentiation)
            out[k] = (m * bank[NDE_POS + k, 1] - kappa * bank[NDE_THR + k, 0]
                      + kt * bank[NDE_POS + k, 0])
        else:
            # s := x as printed (eq. 63): v_hat = x2, a_hat = x3
            out[k] = (m * bank[NDE_POS + k, 2] - kappa * bank[NDE_THR + k, 0]
                      + kt * bank[NDE_POS + k, 1])
    out[2] += m * g


@njit(cache=True, inline="always")
def inner_estimate(bank, prm, acc, out):
    """Eq. 65-66: g_hat = omega'_hat - (nominal omega' of eq. 1 at the filtered rates and
    torques) [rad/s^2] in out (3); acc (3): work."""
    md.body_rate_accel(bank[NDE_OM, 0], bank[NDE_OM + 1, 0], bank[NDE_OM + 2, 0],
                       bank[NDE_TAU, 0], bank[NDE_TAU + 1, 0], bank[NDE_TAU + 2, 0], prm, acc)
    for k in range(3):
        out[k] = bank[NDE_OM + k, 1] - acc[k]


@njit(cache=True, inline="always")
def yaw_signals(bank):
    """The filtered yaw torque tau_r [N m], yaw rate r [rad/s] and its rate r' [rad/s^2]."""
    return bank[NDE_TAU + 2, 0], bank[NDE_OM + 2, 0], bank[NDE_OM + 2, 1]
