"""Thrust-scale estimate kappa (like PX4's hover thrust estimate).

With no vertical external force, the vertical balance of eq. 1 on the NDE-filtered
signals (same filter, same lag on every signal) is

    m a_z = kappa T_z - m g - kt v_z,

so kappa_inst = (m (a_z + g) + kt v_z) / T_z, low-passed with time constant
THR_SCALE_TC [s] and clamped to [0.5, 2].  kappa takes the mass and thrust-coefficient
error (true thrust / m_true ~ kappa nominal thrust / m_nom) out of the translational model
of both wind estimators, so that their F_hat is the external force; the laws compensate
F_hat + (kappa - 1) T.  Not updated while the vertical thrust is small (T_z <= 0.3 m g)
nor during the spin-up after a loss (the first FT_I_HOLD s), when the vertical balance is
far from steady.
"""
from numba import njit

from .. import model as md
from .. import params as pp
from ..laws.odd import clip
from .nde import NDE_POS, NDE_THR


@njit(cache=True, inline="always")
def kappa_step(kappa, bank, prm, vsrc, lost, t_since_switch, dt):
    """The thrust scale after one tick of dt [s] from the NDE bank (estimation/nde.py).

    vsrc: the bank's wind rows filter the velocity (NDE_SRC = 1); lost: rotor judged
    lost (0 none); t_since_switch [s]: time since the switch to the FT controller.
    """
    m = prm[md.I_M]; g = prm[md.I_G]; kt = prm[md.I_KT]
    tc = prm[pp.I_THR_SCALE_TC]; hold = prm[pp.I_FT_I_HOLD]
    c_acc = 1 if vsrc else 2            # filter column of the acceleration; velocity before it
    az_f = bank[NDE_POS + 2, c_acc]; vz_f = bank[NDE_POS + 2, c_acc - 1]
    tz_f = bank[NDE_THR + 2, 0]
    if tc > 0.0 and tz_f > 0.3 * m * g and (lost == 0 or t_since_switch >= hold):
        k_inst = (m * (az_f + g) + kt * vz_f) / tz_f
        kappa += min(1.0, dt / tc) * (k_inst - kappa)
        kappa = clip(kappa, 0.5, 2.0)
    return kappa
