"""laws/ft_model.py: the spin-up wobble as a solution of the reduced-attitude model."""
import numpy as np
import pytest

from autopilot.laws.ft_model import NX, ft_linear_model, wobble_reference

IXX, IYY, IZZ, KR, TAU = 6.4e-3, 6.9e-3, 1.3e-2, 8e-3, 0.02


@pytest.mark.parametrize("axis,r", [(1, 0.6), (1, 2.3), (0, -0.6), (0, -2.3)])
def test_the_wobble_is_a_trajectory_of_the_model_with_the_asked_actuated_tilt(axis, r):
    """wobble_reference: the actuated tilt is amp sin(phase), and the state and torque it gives
    satisfy the reduced-attitude model, x' = A x + B u, with x' = om dx/dphase."""
    amp, om = 0.4, 2.0 * np.pi * 2.0
    A, B, E = ft_linear_model(r, axis, IXX, IYY, IZZ, KR, TAU)
    ja = 0 if axis == 1 else 1
    h = 1e-5
    for phase in np.linspace(0.0, 2.0 * np.pi, 13):
        x = np.zeros(NX)
        u = wobble_reference(r, axis, IXX, IYY, IZZ, KR, TAU, amp, phase, om, x)
        assert x[ja] == pytest.approx(amp * np.sin(phase), abs=1e-12)
        xp = np.zeros(NX); xm = np.zeros(NX)
        wobble_reference(r, axis, IXX, IYY, IZZ, KR, TAU, amp, phase + h, om, xp)
        wobble_reference(r, axis, IXX, IYY, IZZ, KR, TAU, amp, phase - h, om, xm)
        x_dot = om * (xp - xm) / (2.0 * h)
        resid = x_dot - (A @ x + B[:, 0] * u)
        assert np.abs(resid).max() < 1e-6 * np.abs(x_dot).max()
    # the torque it takes is about the inertia times the tilt's acceleration, amp om^2
    i_a = IYY if axis == 1 else IXX
    us = [wobble_reference(r, axis, IXX, IYY, IZZ, KR, TAU, amp, ph, om, np.zeros(NX))
          for ph in np.linspace(0.0, 2.0 * np.pi, 64)]
    assert max(np.abs(us)) == pytest.approx(i_a * amp * om ** 2, rel=0.15)


def test_a_wobble_of_no_amplitude_is_no_reference():
    x = np.full(NX, 7.0)
    u = wobble_reference(2.0, 1, IXX, IYY, IZZ, KR, TAU, 0.0, 0.7, 12.0, x)
    assert u == 0.0 and np.all(x == 0.0)
