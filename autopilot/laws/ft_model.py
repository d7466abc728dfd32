"""The reduced-attitude model of the fault-tolerant laws and its solutions.

The model (laws/fault_tolerant.py's module docstring gives it in full): linearised about the
spinning level hover omega = (0, 0, r) [rad/s], the states xi = (n_Bx, n_By, p, q, tau_act) of
the desired thrust direction in body axes, the body rates [rad/s] and the pair's torque [N m]
obey xi' = A xi + B tau_cmd + E g, with the pair on roll (axis 0) or on pitch (axis 1).
:func:`wobble_reference` is the spin-up wobble's solution of it (FT_WOB_A, laws/ft_stage.py
spin_up_wobble).
"""
import math

import numpy as np
from numba import njit

NX = 5


def ft_linear_model(r, axis, ixx, iyy, izz, kr, tau_rotor):
    """(A, B, E) of the reduced-attitude model above; axis 0: pair acts on roll, 1: on pitch."""
    A = np.zeros((NX, NX))
    ft_model_matrix(r, axis, ixx, iyy, izz, kr, tau_rotor, A)
    B = np.zeros((NX, 1)); B[4, 0] = 1.0 / tau_rotor
    E = np.zeros((NX, 2)); E[2, 0] = 1.0; E[3, 1] = 1.0
    return A, B, E


@njit(cache=True)
def ft_model_matrix(r, axis, ixx, iyy, izz, kr, tau_rotor, A):
    """A (5x5) of the reduced-attitude model (see the module docstring), in place."""
    for i in range(NX):
        for j in range(NX):
            A[i, j] = 0.0
    A[0, 1] = r; A[0, 3] = -1.0
    A[1, 0] = -r; A[1, 2] = 1.0
    A[2, 2] = -kr / ixx; A[2, 3] = -(izz - iyy) * r / ixx
    A[3, 2] = -(ixx - izz) * r / iyy; A[3, 3] = -kr / iyy
    if axis == 0:
        A[2, 4] = 1.0 / ixx
    else:
        A[3, 4] = 1.0 / iyy
    A[4, 4] = -1.0 / tau_rotor


@njit(cache=True)
def wobble_reference(r, axis, ixx, iyy, izz, kr, tau_rotor, amp, phase, om, xw):
    """The spin-up wobble: a solution of the reduced-attitude model (module docstring; A at the
    spin r [rad/s], inertias [kg m^2], drag kr [N m s], rotor time constant tau_rotor [s]) whose
    actuated tilt (n_Bx with the pair on pitch, axis 1; n_By on roll, axis 0) is amp sin(phase)
    [rad], phase = om t, om [rad/s].

    The steady sinusoidal one: with the torque command u = Re(U e^{j phase}) the state is
    Re(X U e^{j phase}), (j om I - A) X = B, U fixed by the actuated tilt.  Writes that state now
    into xw (5: n_Bx, n_By, p, q, tau_act) and returns u [N m].  Followed as a reference (the
    state and the torque both), the wobble is a trajectory of the design model, so the feedback
    only corrects what the vehicle does besides it, the unactuated axis' part included."""
    A = np.empty((NX, NX))
    ft_model_matrix(r, axis, ixx, iyy, izz, kr, tau_rotor, A)
    # (j om I - A)(xr + j xi) = B as a real system of twice the size
    M = np.zeros((2 * NX, 2 * NX))
    rhs = np.zeros(2 * NX)
    for i in range(NX):
        for j in range(NX):
            M[i, j] = -A[i, j]
            M[NX + i, NX + j] = -A[i, j]
        M[i, NX + i] = -om
        M[NX + i, i] = om
    rhs[4] = 1.0 / tau_rotor
    X = np.linalg.solve(M, rhs)
    ja = 0 if axis == 1 else 1
    xr = X[ja]; xim = X[NX + ja]
    den = xr * xr + xim * xim
    # the actuated tilt Re(X_ja U e^{j phase}) = amp sin(phase): X_ja U = -j amp
    ur = -amp * xim / den; ui = -amp * xr / den
    c = math.cos(phase); sn = math.sin(phase)
    for k in range(NX):
        zr = X[k] * ur - X[NX + k] * ui
        zi = X[k] * ui + X[NX + k] * ur
        xw[k] = zr * c - zi * sn
    return ur * c - ui * sn
