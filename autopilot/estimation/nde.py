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
"""
from numba import njit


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
