"""The integral sliding mode with a terminal reaching law around the linear FT law
(laws/ft_ism.py): sigma starts at zero, stays there on the design model, and on a vehicle
whose inertia and drag differ from the design the switching torque brings the actuated
axis back to the design model's response."""
import numpy as np
import pytest

from autopilot import model as md
from autopilot import params as pp
from autopilot.laws.ft_ism import ISM_N, ism_reaching, ism_step

DT = 0.002
KP = 3.0            # 1/s, the nominal rate loop: slower than the ISM (FT_ISM_K), as the FT tilt modes are


def prm(**kw):
    ps = pp.ParamStore()
    ps.update(kw)
    return ps.pack()


def fly_axis(p, i_scale, kr_scale, t_end=3.0, ism_on=True, axis=1):
    """The actuated axis alone (spin r = 0, the other axis at rest): w' = (-kr w + tau) / I, a
    PD-like nominal torque toward w = 0.5 rad/s and the ISM's torque, through the rotor lag.
    Returns (w, w of the design model under the nominal law, sigma) per tick."""
    ia_nom = p[md.I_IYY] if axis == 1 else p[md.I_IXX]
    ia, kr = ia_nom * i_scale, p[md.I_KR] * kr_scale
    w = w_nom = 0.0
    tau_act = tau_nom = 0.0
    ism = np.zeros(ISM_N)
    tel = np.zeros(4)
    out = []
    for k in range(int(t_end / DT)):
        omega = np.zeros(3)
        omega[axis] = w
        t_lin = -ia_nom * KP * (w - 0.5)
        t_s = ism_step(omega, tau_act, np.zeros(3), axis, p[md.I_KR], 1.0, k * DT, ism, p, DT, tel) \
            if ism_on else 0.0
        w += DT * (-kr * w + tau_act) / ia                     # explicit Euler, as the ISM's model
        tau_act += DT / p[md.I_TAU] * (t_lin + t_s - tau_act)
        # the design model under its own nominal law
        t_lin_nom = -ia_nom * KP * (w_nom - 0.5)
        w_nom += DT * (-p[md.I_KR] * w_nom + tau_nom) / ia_nom
        tau_nom += DT / p[md.I_TAU] * (t_lin_nom - tau_nom)
        out.append((w, w_nom, tel[0]))
    return np.array(out)


@pytest.mark.parametrize("axis", [0, 1])
def test_sigma_stays_zero_on_the_design_model(axis):
    a = fly_axis(prm(), 1.0, 1.0, axis=axis)
    assert np.abs(a[:, 2]).max() < 1e-9
    assert np.abs(a[:, 0] - a[:, 1]).max() < 1e-9


@pytest.mark.parametrize("i_scale,kr_scale", [(0.4, 1.7), (1.7, 0.3), (0.3, 0.3)])
def test_the_switching_torque_restores_the_design_response(i_scale, kr_scale):
    p = prm()
    with_ism = fly_axis(p, i_scale, kr_scale)
    without = fly_axis(p, i_scale, kr_scale, ism_on=False)
    err_with = np.abs(with_ism[:, 0] - with_ism[:, 1]).max()
    err_without = np.abs(without[:, 0] - without[:, 1]).max()
    assert err_with < 0.5 * err_without, (err_with, err_without)


def test_the_terminal_term_dominates_close_to_the_surface():
    p = prm()
    lin, term = ism_reaching(0.5 * p[pp.I_FT_ISM_EPS], p)     # inside the eq. 68 layer
    assert term > lin > 0.0
    lin, term = ism_reaching(2.0 * p[pp.I_FT_ISM_EPS], p)
    assert term > lin > 0.0
    lin, term = ism_reaching(1.0, p)
    assert lin > term > 0.0
    # odd, and the eq. 68 boundary in rad/s: the sigmoid inside eps, the sign outside
    assert ism_reaching(-0.3, p)[1] == pytest.approx(-ism_reaching(0.3, p)[1])
    eps = p[pp.I_FT_ISM_EPS]
    m = p[pp.I_FT_ISM_M]
    assert ism_reaching(2 * eps, p)[1] == pytest.approx(m * (2 * eps) ** p[pp.I_FT_ISM_GAM])


def test_the_switching_torque_is_clipped():
    p = prm(FT_ISM_TMAX=0.01)
    ism = np.zeros(ISM_N)
    tel = np.zeros(4)
    ism_step(np.zeros(3), 0.0, np.zeros(3), 1, p[md.I_KR], 1.0, 0.0, ism, p, DT, tel)
    t = ism_step(np.array([0.0, 5.0, 0.0]), 0.0, np.zeros(3), 1, p[md.I_KR], 1.0, 1.0, ism, p, DT, tel)
    assert t == pytest.approx(-0.01)
