"""The nonsingular terminal sliding-mode FT law (laws/ft_ntsmc.py): its output's derivatives
on the reduced-attitude model, the mirror image between the pair axes, the output schedule
and the terminal surface's finite-time convergence under its reaching law."""
import numpy as np
import pytest

from autopilot import params as pp
from autopilot.laws.ft_ntsmc import (
    FT_NT_A,
    FT_NT_C,
    FT_NT_R,
    ntsmc_canonical,
    ntsmc_output,
    ntsmc_reaching,
    ntsmc_schedule,
)
from autopilot.laws.odd import opow

IXX, IYY, IZZ, KR = 6.4e-3, 6.9e-3, 1.3e-2, 8e-3


def canonical_rhs(r, e, tau):
    """The canonical reduced-attitude model (module doc), errors about xi* = 0."""
    w1 = (IZZ - IYY) * r / IXX
    w2 = (IXX - IZZ) * r / IYY
    return np.array([r * e[1] - e[3], e[2] - r * e[0], -KR / IXX * e[2] - w1 * e[3],
                     -KR / IYY * e[3] - w2 * e[2] + tau / IYY])


@pytest.mark.parametrize("r", [0.5, 2.0, 6.0])
def test_output_derivatives_match_the_model(r):
    a, c = ntsmc_schedule(r, 1.0)
    w1 = (IZZ - IYY) * r / IXX
    w2 = (IXX - IZZ) * r / IYY
    rng = np.random.default_rng(3)
    for _ in range(5):
        e = rng.normal(size=4) * 0.2
        tau = rng.normal() * 0.01
        y, yd, f, b = ntsmc_output(r, a, c, KR / IXX, w1, w2, KR / IYY, IYY, e, tau)
        h = 1e-6
        e1 = e + h * canonical_rhs(r, e, tau)
        y1, yd1, _, _ = ntsmc_output(r, a, c, KR / IXX, w1, w2, KR / IYY, IYY, e1, tau)
        assert (y1 - y) / h == pytest.approx(yd, rel=1e-4, abs=1e-7)
        assert (yd1 - yd) / h == pytest.approx(f + b * tau, rel=1e-4, abs=1e-6)
        assert abs(b) > 0.0                       # relative degree two from the pair torque


def test_mirror_image_is_an_involution():
    v = (0.1, -0.2, 0.3, -0.4)
    assert ntsmc_canonical(1, *v) == v
    assert ntsmc_canonical(0, *ntsmc_canonical(0, *v)) == v
    assert ntsmc_canonical(0, *v) == (-0.2, 0.1, 0.4, -0.3)


def test_schedule_fades_to_the_actuated_tilt_at_rest_and_follows_the_table():
    assert ntsmc_schedule(0.0, 1.0) == (0.0, 0.0)
    assert ntsmc_schedule(-3.0, 1.0) == (0.0, 0.0)
    for r, a, c in zip(FT_NT_R[2:], FT_NT_A[2:], FT_NT_C[2:]):
        assert ntsmc_schedule(r, 1.0) == pytest.approx((a, c))
    mid = 0.5 * (FT_NT_R[3] + FT_NT_R[4])
    assert ntsmc_schedule(mid, 1.0)[1] == pytest.approx(0.5 * (FT_NT_C[3] + FT_NT_C[4]))
    assert ntsmc_schedule(50.0, 1.0) == pytest.approx((FT_NT_A[-1], FT_NT_C[-1]))


def test_reaching_law_brings_the_output_to_zero_in_finite_time():
    """y'' = the commanded y'' (the equivalent control cancels the rest): the surface is
    reached and y, y' go to zero; the terminal terms carry part of the command."""
    prm = pp.ParamStore().pack()
    ratio = prm[pp.I_FT_NT_P] / prm[pp.I_FT_NT_Q]
    assert 1.0 < ratio < 2.0
    y, yd, dt = 0.3, 0.0, 1e-4
    terminal = 0.0
    for _ in range(int(4.0 / dt)):
        s, ydd, term = ntsmc_reaching(y, yd, 0.0, prm)
        assert s == pytest.approx(y + opow(yd, ratio) / prm[pp.I_FT_NT_BETA])
        terminal = max(terminal, abs(term))
        y, yd = y + dt * yd, yd + dt * ydd
    assert abs(y) < 1e-3 and abs(yd) < 1e-2
    assert terminal > 0.1


def _output_zeros(r, a, c, ixx, iyy, izz, kr):
    """The two zeros of the transfer function pair torque -> y of the canonical model."""
    from scipy import signal
    w1 = (izz - iyy) * r / ixx
    w2 = (ixx - izz) * r / iyy
    A = np.array([[0, r, 0, -1], [-r, 0, 1, 0], [0, 0, -kr / ixx, -w1], [0, 0, -w2, -kr / iyy]])
    B = np.array([[0.0], [0.0], [0.0], [1.0 / iyy]])
    C = np.array([[np.cos(a), np.sin(a), c, 0.0]])
    num, _ = signal.ss2tf(A, B, C, np.zeros((1, 1)))
    return np.roots(num[0][-3:])                 # relative degree two: a second-order numerator


@pytest.mark.parametrize("r", [0.5, 1.0, 1.2, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 13.0])
def test_output_zero_dynamics_are_stable_over_the_whole_error_set(r):
    """With y held at zero the rest of the reduced attitude must decay: the output's zeros
    are in the left half plane for the nominal airframe and every draw of the 70 % error set
    with no estimate (inertia common factor and kr each +-70 %, +-10 % per axis).  Measured:
    worst real part -0.17 ... -0.29 1/s over the rows, nominal -0.5 ... -1.1."""
    i0, kr0 = np.array([5.9e-3, 5.9e-3, 1.16e-2]), 6e-3
    a, c = ntsmc_schedule(r, 1.0)
    rng = np.random.default_rng(20)
    worst = _output_zeros(r, a, c, *i0, kr0).real.max()
    assert worst < -0.4
    for _ in range(200):
        inertia = i0 * (1 + rng.uniform(-0.7, 0.7)) * (1 + rng.uniform(-0.1, 0.1, 3))
        worst = max(worst, _output_zeros(r, a, c, *inertia, kr0 * (1 + rng.uniform(-0.7, 0.7))).real.max())
    assert worst < -0.1, worst
