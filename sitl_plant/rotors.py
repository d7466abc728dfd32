"""Rotor (motor + propeller) speed dynamics: paper eq. 4, w = K / (tau s + 1) w_cmd.

As an ODE: w_dot = (w_target - w) / tau with
    w_cmd_clipped = clip(w_cmd, w_min, w_max)
    w_target      = clip(K * w_cmd_clipped, w_min, w_max)
so the speed can never leave [w_min, w_max] (rad/s).

Integration (project choice): the command is held constant over a physics step, so the
lag is integrated EXACTLY:  w(t0 + s) = w_target + (w(t0) - w_target) exp(-s / tau).
The body RK4 evaluates the thrust at its stage times with these exact rotor speeds
(s = 0, h/2, h/2, h), which is RK4 on the non-autonomous body ODE and is stable for any
tau / dt ratio. :func:`rotor_derivative` is the same lag as a derivative (for
``solve_ivp`` cross-checks on the 16-state system).

Faults do not enter here: a lost propeller (effectiveness 0, see dynamics.py) leaves the
motor turning at its commanded speed and the reported speed unaffected.
"""

from __future__ import annotations

import math

import numba

from .airframe import P_K, P_TAU, P_WMAX, P_WMIN


@numba.njit(cache=True)
def rotor_target(rotor_cmd, params, out):
    """out[i] = clip(K * clip(rotor_cmd[i], w_min, w_max), w_min, w_max) (rad/s).

    A NaN command is treated as w_min (motor off) rather than poisoning the state.
    """
    w_min = params[P_WMIN]
    w_max = params[P_WMAX]
    k = params[P_K]
    for i in range(4):
        c = rotor_cmd[i]
        if not (c >= w_min):  # also catches NaN
            c = w_min
        elif c > w_max:
            c = w_max
        c = k * c
        if c < w_min:
            c = w_min
        elif c > w_max:
            c = w_max
        out[i] = c


@numba.njit(cache=True)
def rotor_speed_after(rotor_w0, target, params, s, out):
    """Exact solution of eq. 4 after s seconds with a constant target: out (rad/s)."""
    rotor_speed_decayed(rotor_w0, target, params, math.exp(-s / params[P_TAU]), out)


@numba.njit(cache=True)
def rotor_speed_decayed(rotor_w0, target, params, decay, out):
    """out = target + (rotor_w0 - target) * decay, clipped (decay = exp(-s / tau))."""
    w_min = params[P_WMIN]
    w_max = params[P_WMAX]
    for i in range(4):
        w = target[i] + (rotor_w0[i] - target[i]) * decay
        if w < w_min:
            w = w_min
        elif w > w_max:
            w = w_max
        out[i] = w


@numba.njit(cache=True)
def rotor_derivative(rotor_w, target, params, out):
    """Eq. 4 as an ODE: out[i] = (target[i] - rotor_w[i]) / tau (rad/s^2)."""
    inv_tau = 1.0 / params[P_TAU]
    for i in range(4):
        out[i] = (target[i] - rotor_w[i]) * inv_tau
