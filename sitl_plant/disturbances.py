"""External disturbances of eq. 1: wind force F_d (world, N), inner-loop torque Delta d
(body, N m), and the model error of section 4 ("70 % parameter error at most").

Wind parameter array (float64, length ``N_WIND``, index constants ``WIND_*`` / ``TURB_*``)::

    WIND_FORM      0 off, 1 constant, 2 paper (see below)
    WIND_AMP       amplitude factor (1) multiplying the deterministic form
    WIND_FX/FY/FZ  constant force components, N (form "constant" only)
    WIND_T_ON      deterministic form active for t_on <= t < t_off (s, simulation time)
    WIND_T_OFF
    TURB_SIGMA_X/Y/Z  turbulence intensity per world axis, N (1 sigma, stationary)
    TURB_TAU_X/Y/Z    turbulence correlation time per axis, s

Forms (t = simulation time in s, forces in N, world frame):
  * constant: F = amp * (FX, FY, FZ)
  * paper (section 4.2): Fdx = amp (0.25 + 0.1 sin t + 0.1 cos t),
    Fdy = amp (-0.25 - 0.1 sin t - 0.1 cos t), Fdz = 0. The paper uses it for 40 s <= t < 50 s.

Turbulence: a first-order Gauss-Markov process per axis, discretised exactly per physics
step (zero-order hold over the step), n_k standard normals drawn in Python from a seeded
``np.random.Generator``::

    T_{k+1} = a T_k + sigma sqrt(1 - a^2) n_k,   a = exp(-dt / tau_turb)

It is added on top of the deterministic form and is NOT gated by the time window.

Disturbance torque array (float64, length ``N_TORQUE``, index constants ``TORQUE_*``)::

    TORQUE_T_ON, TORQUE_T_OFF    active for t_on <= t < t_off (s)
    TORQUE_CONST + j             constant, N m        (j = 0, 1, 2 for p, q, r axes)
    TORQUE_AMP + j               sinusoid amplitude, N m
    TORQUE_OMEGA + j             sinusoid angular frequency, rad/s
    TORQUE_PHASE + j             sinusoid phase, rad
    Delta d_j(t) = const_j + amp_j sin(omega_j t + phase_j)

Project default for section 4.1's "more disturbances are added to the inner loop after the
failure" (the paper gives no numbers): :func:`paper_failure_torque_params` =
(0.01 sin t, 0.01 cos t, 0.01 sin t) N m from t = 8 s on. 0.01 N m is about 1 % of the
roll/pitch torque authority (l b w_max^2 = 1.28 N m) and gives 1.7 rad/s^2 on x_b / y_b.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .airframe import Airframe

N_WIND = 13
(WIND_FORM, WIND_AMP, WIND_FX, WIND_FY, WIND_FZ, WIND_T_ON, WIND_T_OFF,
 TURB_SIGMA_X, TURB_SIGMA_Y, TURB_SIGMA_Z, TURB_TAU_X, TURB_TAU_Y, TURB_TAU_Z) = range(13)
TURB_SIGMA = TURB_SIGMA_X
TURB_TAU = TURB_TAU_X

WIND_FORM_OFF = 0
WIND_FORM_CONSTANT = 1
WIND_FORM_PAPER = 2

N_TORQUE = 14
TORQUE_T_ON = 0
TORQUE_T_OFF = 1
TORQUE_CONST = 2
TORQUE_AMP = 5
TORQUE_OMEGA = 8
TORQUE_PHASE = 11

#: Default amplitude of the project's "section 4 extra inner-loop disturbance", N m.
PAPER_FAILURE_TORQUE_AMPLITUDE = 0.01


# --------------------------------------------------------------------------- builders
def wind_params(form: str = "off", *, force=(0.0, 0.0, 0.0), amplitude: float = 1.0,
                t_on: float = 0.0, t_off: float = math.inf,
                turbulence_sigma=(0.0, 0.0, 0.0), turbulence_tau=(1.0, 1.0, 1.0)) -> np.ndarray:
    """Build a wind parameter array. form: "off", "constant" (uses ``force``, N) or "paper"."""
    forms = {"off": WIND_FORM_OFF, "constant": WIND_FORM_CONSTANT, "paper": WIND_FORM_PAPER}
    if form not in forms:
        raise ValueError(f"wind form must be one of {sorted(forms)}, got {form!r}")
    sigma = np.broadcast_to(np.asarray(turbulence_sigma, dtype=np.float64), (3,))
    tau = np.broadcast_to(np.asarray(turbulence_tau, dtype=np.float64), (3,))
    if np.any(sigma < 0) or np.any(~(tau > 0)):
        raise ValueError("turbulence sigma must be >= 0 and tau > 0")
    out = np.zeros(N_WIND)
    out[WIND_FORM] = forms[form]
    out[WIND_AMP] = amplitude
    out[WIND_FX:WIND_FZ + 1] = np.asarray(force, dtype=np.float64)
    out[WIND_T_ON] = t_on
    out[WIND_T_OFF] = t_off
    out[TURB_SIGMA_X:TURB_SIGMA_Z + 1] = sigma
    out[TURB_TAU_X:TURB_TAU_Z + 1] = tau
    return out


def paper_wind_params(amplitude: float = 1.0, t_on: float = 40.0, t_off: float = 50.0) -> np.ndarray:
    """Section 4.2 lateral wind, 40 s <= t < 50 s by default."""
    return wind_params("paper", amplitude=amplitude, t_on=t_on, t_off=t_off)


def torque_params(*, const=(0.0, 0.0, 0.0), amplitude=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0),
                  phase=(0.0, 0.0, 0.0), t_on: float = 0.0, t_off: float = math.inf) -> np.ndarray:
    """Build a body disturbance torque array: const + amplitude sin(omega t + phase), N m."""
    out = np.zeros(N_TORQUE)
    out[TORQUE_T_ON] = t_on
    out[TORQUE_T_OFF] = t_off
    out[TORQUE_CONST:TORQUE_CONST + 3] = np.broadcast_to(np.asarray(const, dtype=np.float64), (3,))
    out[TORQUE_AMP:TORQUE_AMP + 3] = np.broadcast_to(np.asarray(amplitude, dtype=np.float64), (3,))
    out[TORQUE_OMEGA:TORQUE_OMEGA + 3] = np.broadcast_to(np.asarray(omega, dtype=np.float64), (3,))
    out[TORQUE_PHASE:TORQUE_PHASE + 3] = np.broadcast_to(np.asarray(phase, dtype=np.float64), (3,))
    return out


def paper_failure_torque_params(t_on: float = 8.0, t_off: float = math.inf,
                                amplitude: float = PAPER_FAILURE_TORQUE_AMPLITUDE) -> np.ndarray:
    """Project default for section 4's extra inner-loop disturbance after the failure:
    (a sin t, a cos t, a sin t) N m with a = 0.01, active from t_on (8 s, the failure time)."""
    return torque_params(amplitude=(amplitude, amplitude, amplitude), omega=(1.0, 1.0, 1.0),
                         phase=(0.0, 0.5 * math.pi, 0.0), t_on=t_on, t_off=t_off)


# --------------------------------------------------------------------------- kernels
@numba.njit(cache=True)
def wind_force(wind, t, out):
    """Deterministic wind force at time t (s) into out (3, N, world frame). No turbulence."""
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    form = wind[WIND_FORM]
    if form == WIND_FORM_OFF or not (wind[WIND_T_ON] <= t < wind[WIND_T_OFF]):
        return
    amp = wind[WIND_AMP]
    if form == WIND_FORM_CONSTANT:
        out[0] = amp * wind[WIND_FX]
        out[1] = amp * wind[WIND_FY]
        out[2] = amp * wind[WIND_FZ]
    elif form == WIND_FORM_PAPER:
        s = 0.1 * math.sin(t) + 0.1 * math.cos(t)
        out[0] = amp * (0.25 + s)
        out[1] = amp * (-0.25 - s)


@numba.njit(cache=True)
def turbulence_active(wind):
    return wind[TURB_SIGMA_X] > 0.0 or wind[TURB_SIGMA_Y] > 0.0 or wind[TURB_SIGMA_Z] > 0.0


@numba.njit(cache=True)
def turbulence_step(turb_force, wind, normals3, dt):
    """Advance the Gauss-Markov turbulence (3, N) by dt with standard normals normals3 (3)."""
    for j in range(3):
        sigma = wind[TURB_SIGMA_X + j]
        a = math.exp(-dt / wind[TURB_TAU_X + j])
        turb_force[j] = a * turb_force[j] + sigma * math.sqrt(1.0 - a * a) * normals3[j]


@numba.njit(cache=True)
def disturbance_torque(torque, t, out):
    """Body disturbance torque Delta d at time t (s) into out (3, N m)."""
    if not (torque[TORQUE_T_ON] <= t < torque[TORQUE_T_OFF]):
        out[0] = 0.0
        out[1] = 0.0
        out[2] = 0.0
        return
    for j in range(3):
        amp = torque[TORQUE_AMP + j]
        out[j] = torque[TORQUE_CONST + j]
        if amp != 0.0:
            out[j] += amp * math.sin(torque[TORQUE_OMEGA + j] * t + torque[TORQUE_PHASE + j])


# --------------------------------------------------------------------------- model error
def draw_model_error(airframe: Airframe, e: float, rng: np.random.Generator) -> Airframe:
    """The true vehicle for a "model error up to e" (e = 0.7 for the paper's 70 %).

    Uniform draws U(a, b) from ``rng``, in this order:
      * inertia: one common factor (1 + U(-e, e)) for Ixx, Iyy, Izz together, times an
        independent (1 + U(-e/7, e/7)) per axis (keeps the inertia physically plausible);
      * kt and kr: each (1 + U(-e, e));
      * m: (1 + U(-e/3.5, e/3.5));
      * b and d: each (1 + U(-e/7, e/7)).
    g, the rotor limits, tau and K are unchanged. e = 0 returns ``airframe`` itself.
    """
    if not (0.0 <= e < 1.0):
        raise ValueError(f"model error e must be in [0, 1), got {e!r}")
    if e == 0.0:
        return airframe

    def factor(spread: float) -> float:
        return 1.0 + float(rng.uniform(-spread, spread))

    common = factor(e)
    ixx = airframe.Ixx * common * factor(e / 7.0)
    iyy = airframe.Iyy * common * factor(e / 7.0)
    izz = airframe.Izz * common * factor(e / 7.0)
    kt = airframe.kt * factor(e)
    kr = airframe.kr * factor(e)
    m = airframe.m * factor(e / 3.5)
    b = airframe.b * factor(e / 7.0)
    d = airframe.d * factor(e / 7.0)
    return airframe.replace(Ixx=ixx, Iyy=iyy, Izz=izz, kt=kt, kr=kr, m=m, b=b, d=d,
                            name=f"{airframe.name}+model_error({e:g})")
