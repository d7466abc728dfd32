"""Design model of the robust gain table FT_TAB_R / FT_TAB_K of laws/fault_tolerant.py
(docs/fault_tolerant_law.md); ``tools/design_ft_table.py`` is its command line. Off line
only (numpy, scipy): the kernels never import it.

Method:

* Whole-loop linear model in the body (rotating) frame for a constant spin r:
  horizontal position, velocity and position integral (world vectors seen in body
  axes), the reduced-attitude states (n_Bx, n_By, p, q, tau_act) and the
  FT position PID (FT_KP, FT_KD, FT_KI) with the desired-direction rate
  feedforward (FT_NDOT_K), as the kernel flies it once spinning.  Its worst
  decay is the spectral abscissa max Re(eig).
* Plants: ``--plants`` seeded random draws of the 70 % error set (inertia common
  factor known to +-serr, +-10 % per axis, kr anywhere in +-70 %, spin limited to
  what each draw allows) plus 24 corners.  Same draws for every r.
* Stage A (minimax), each r not in --refine: Nelder-Mead on the 5 gains (scaled by the
  nominal pole-placement gain), objective worst abscissa over the feasible plants
  (with and without the position integrator) + 1e-3 |x|^2, from six pole-placement
  starts; the best is polished.
* Stage B (penalised), each r in --refine: the objective adds 3 max(0, w + 0.15)
  and 0.2 max(nominal abscissa, -1.2), every other feasible plant; started from
  the stage-A rows and one pole-placement gain.
"""
from __future__ import annotations

import numpy as np

from .. import params as pp
from .fault_tolerant import ft_gains
from .ft_model import NX, ft_model_matrix

# nominal airframe (airframes/paper_quad.toml, the paper's section 4)
I0 = np.array([5.9e-3, 5.9e-3, 1.16e-2])
KR0 = 6e-3
M0 = 0.5
D0 = 4.8e-3
G = 9.81
TAU = 0.02          # rotor time constant [s]

_DEF = pp.ParamStore()
KP = _DEF.get("FT_KP"); KD = _DEF.get("FT_KD"); KI = _DEF.get("FT_KI"); KFF = _DEF.get("FT_NDOT_K")
PP = dict(a=_DEF.get("FT_P_TILT"), b=_DEF.get("FT_P_RATE"), c=_DEF.get("FT_P_RATE_I"),
          act=_DEF.get("FT_P_ACT"))


def closed_loop(r, K, plant, axis=1, kp=KP, kd=KD, ki=0.0, kff=KFF, outer=True):
    """11x11 closed-loop matrix: chi(2) v(2) zeta(2) n_B(2) p q tau_act, body frame at spin r.

    plant = (Ixx, Iyy, Izz, kr).  axis 1: the pair acts on pitch (rotor 2 or 4 lost).
    """
    ixx, iyy, izz, kr = plant[:4]
    n = 11
    A = np.zeros((n, n))
    Jm = np.array([[0.0, r], [-r, 0.0]])     # a world-fixed vector seen in the spinning body
    A[0:2, 0:2] = Jm; A[0:2, 2:4] = np.eye(2)
    A[2:4, 2:4] = Jm; A[2:4, 6:8] = -G * np.eye(2)
    A[4:6, 4:6] = Jm; A[4:6, 0:2] = np.eye(2)
    # the inner reduced-attitude states (n_Bx, n_By, p, q, tau): the autopilot's own model
    inner = np.zeros((NX, NX))
    ft_model_matrix(r, axis, ixx, iyy, izz, kr, TAU, inner)
    A[6:11, 6:11] = inner
    # controller: n_B error = a_cmd / g + tilt, a_cmd = -kp chi - kd v - ki zeta
    C = np.zeros((5, n))
    if outer:
        C[0:2, 0:2] = -kp / G * np.eye(2); C[0:2, 2:4] = -kd / G * np.eye(2)
        C[0:2, 4:6] = -ki / G * np.eye(2)
    C[0:2, 6:8] = np.eye(2)
    nd = np.zeros((2, n))                     # desired-direction rate in body axes
    if outer:
        nd[:, 2:4] = -kp / G * np.eye(2); nd[:, 6:8] = kd * np.eye(2); nd[:, 0:2] = -ki / G * np.eye(2)
    C[2, 8] = 1.0; C[2, :] += kff * nd[1]
    C[3, 9] = 1.0; C[3, :] -= kff * nd[0]
    C[4, 10] = 1.0
    A[10, :] += -(np.asarray(K) @ C) / TAU
    return A


def abscissa(r, K, plant, axis=1, ki=0.0, **kw):
    """Worst closed-loop decay max Re(eig) of the whole loop (integrator states only if ki)."""
    A = closed_loop(r, K, plant, axis, ki=ki, **kw)
    idx = [0, 1, 2, 3, 6, 7, 8, 9, 10] if ki == 0.0 else list(range(11))
    return float(np.max(np.linalg.eigvals(A[np.ix_(idx, idx)]).real))


def pp_gain(r, kr=KR0, I=I0, a=PP["a"], b=PP["b"], c=PP["c"], act=PP["act"], axis=1):
    """The kernel's pole-placement gain (ft_gains)."""
    K = np.zeros(5)
    ft_gains(r, axis, I[0], I[1], I[2], kr, TAU, a, b, c, act, K)
    return K


def sample_plants(n, seed=0, e=0.7, serr=0.12):
    """n seeded draws + 24 corners: (Ixx, Iyy, Izz, kr / s_abs, s_abs, d factor, m factor)."""
    rng = np.random.default_rng(seed)
    P = []
    for _ in range(n):
        c = 1 + rng.uniform(-serr, serr)
        sabs = 1 + rng.uniform(-e, e)
        ixx = I0[0] * c * (1 + rng.uniform(-e / 7, e / 7))
        iyy = I0[1] * c * (1 + rng.uniform(-e / 7, e / 7))
        izz = I0[2] * c * (1 + rng.uniform(-e / 7, e / 7))
        krn = KR0 * (1 + rng.uniform(-e, e)) / sabs
        dd = 1 + rng.uniform(-e / 7, e / 7)
        mm = 1 + rng.uniform(-e / 3.5, e / 3.5)
        P.append((ixx, iyy, izz, krn, sabs, dd, mm))
    for c in (1 - serr, 1 + serr):
        for zx in (0.9, 1.1):
            for zz in (0.9, 1.1):
                for k in (0.3 / 1.7, 1.0, 1.7 / 0.3):
                    P.append((I0[0] * c * zx, I0[1] * c * zx, I0[2] * c * zz, KR0 * k, 1.0, 1.0, 1.0))
    return P


def feasible(r, pl):
    """The draw can spin at |r| (steady spin d m g / kr, with margin) and its kr is in +-70 %."""
    krn, sabs = pl[3], pl[4]
    return (abs(r) <= 1.1 * D0 * M0 * G * 1.1 * 1.2 / (krn * sabs)
            and 0.29 * KR0 <= krn * sabs <= 1.71 * KR0)


def worst(r, K, plants, axis=1):
    """Worst abscissa over the plants, with and without the position integrator."""
    w = -9.0
    for pl in plants:
        w = max(w, abscissa(r, K, pl, axis, ki=0.0), abscissa(r, K, pl, axis, ki=KI))
    return w


NOMINAL = (I0[0], I0[1], I0[2], KR0)


def _best_of_starts(f, starts, maxfev, polish_maxfev):
    """Nelder-Mead from each start (maxfev evaluations), then a finer run from the best
    (polish_maxfev); returns the best point found."""
    from scipy.optimize import minimize

    best = None
    for x0 in starts:
        res = minimize(f, x0, method="Nelder-Mead", options=dict(maxfev=maxfev, xatol=1e-3, fatol=1e-4))
        if best is None or res.fun < best.fun:
            best = res
    res = minimize(f, best.x, method="Nelder-Mead",
                   options=dict(maxfev=polish_maxfev, xatol=1e-4, fatol=1e-5))
    if res.fun < best.fun:
        best = res
    return best.x


def design_minimax(r, plants):
    """Stage A: the gains minimising the worst abscissa over the feasible plants at spin r."""
    pls = [p for p in plants if feasible(r, p)]
    sc = np.abs(pp_gain(r)) + 0.05
    f = lambda x: worst(r, x * sc, pls) + 1e-3 * np.sum(x * x)
    starts = [pp_gain(r, a=a, b=b) / sc for a in (0.8, 1.5, 2.5) for b in (8.0, 15.0)]
    return _best_of_starts(f, starts, 800, 2000) * sc


def design_penalised(r, plants, starts):
    """Stage B: the penalised design at spin r, started from the rows ``starts``."""
    pls = [p for p in plants if feasible(r, p)]
    pls = pls[::2] if len(pls) > 60 else pls
    sc = np.abs(pp_gain(r)) + 0.05

    def f(x):
        w = worst(r, x * sc, pls)
        n = abscissa(r, x * sc, NOMINAL, 1)
        return w + 3 * max(0.0, w + 0.15) + 0.2 * max(n, -1.2) + 1e-3 * np.sum(x * x)

    x0s = [np.asarray(v) / sc for v in starts] + [pp_gain(r, a=0.8, b=8.0) / sc]
    order = np.argsort([f(x) for x in x0s])
    return _best_of_starts(f, [x0s[i] for i in order[:3]], 700, 1200) * sc
