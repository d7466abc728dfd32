"""Pure laws: odd powers, eq. 68 smoothing, allocation, NTSMC axis, outer-loop inversion."""
import math

import numpy as np
import pytest

from autopilot import model as md
from autopilot import params as pp
from autopilot.laws.allocation import allocate3, allocate4, allocate_pair, thrust_to_speed
from autopilot.laws.fault_free import attitude_loop, ntsmc_axis, outer_loop
from autopilot.laws.odd import opow, sgmf, wrap_pi
from autopilot.laws.reference import ref_step

PRM = pp.ParamStore().pack()
NOMINAL_J = np.array([PRM[pp.I_MDL_IXX], PRM[pp.I_MDL_IYY], PRM[pp.I_MDL_IZZ]])   # the law's inertia
L, D, B = PRM[pp.I_MDL_ARM], PRM[pp.I_MDL_D], PRM[pp.I_MDL_B]


@pytest.mark.parametrize("x", [-2.0, -0.3, 0.0, 0.4, 3.0])
@pytest.mark.parametrize("a", [5 / 3, 1 / 3, 11 / 9])
def test_odd_power_keeps_the_sign_and_is_never_nan(x, a):
    y = opow(x, a)
    assert not math.isnan(y)
    assert math.copysign(1, y) == math.copysign(1, x) or x == 0
    assert abs(y) == pytest.approx(abs(x) ** a)


def test_sigmoid_replaces_sign_only_inside_the_boundary():
    alpha, eps = 20.0, 0.2
    assert sgmf(0.5, alpha, eps) == 1.0 and sgmf(-0.5, alpha, eps) == -1.0
    assert sgmf(0.0, alpha, eps) == 0.0
    s = np.linspace(-0.19, 0.19, 41)
    v = np.array([sgmf(x, alpha, eps) for x in s])
    assert np.all(np.diff(v) > 0)               # smooth and monotonic inside
    assert np.all(np.abs(v) < 1.0)
    assert v[20 + 5] == pytest.approx(2 * (1 / (1 + math.exp(-alpha * s[25])) - 0.5))


def test_wrap_pi():
    assert wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_pi(-3 * math.pi / 2) == pytest.approx(math.pi / 2)


def _wrench(f):
    out = np.zeros(4)
    w = np.sqrt(f / B)
    md.rotor_wrench(w, np.ones(4), PRM, out)
    return out


def test_allocation_inverts_the_mixer_when_feasible():
    f = np.zeros(4); tmp = np.zeros(12)
    uf, tp, tq, tr = 5.0, 0.05, -0.04, 0.003
    allocate4(uf, tp, tq, tr, L, D, 0.0, 5.0, f, tmp)
    np.testing.assert_allclose(_wrench(f), [uf, tp, tq, tr], rtol=1e-9, atol=1e-12)


def test_allocation_gives_up_yaw_first_then_attitude_then_collective():
    f = np.zeros(4); tmp = np.zeros(12)
    fmax = 2.0
    # feasible thrust and roll, far too much yaw: yaw is scaled, roll/pitch and thrust kept
    allocate4(5.0, 0.1, 0.0, 0.05, L, D, 0.0, fmax, f, tmp)
    w = _wrench(f)
    assert w[0] == pytest.approx(5.0) and w[1] == pytest.approx(0.1)
    assert 0.0 <= w[3] < 0.05
    assert np.all(f <= fmax + 1e-12) and np.all(f >= -1e-12)
    # too much roll as well: roll is scaled to the headroom, thrust kept, yaw only what is left
    allocate4(7.5, 0.8, 0.0, 0.05, L, D, 0.0, fmax, f, tmp)
    w = _wrench(f)
    assert w[0] == pytest.approx(7.5)
    assert w[1] == pytest.approx(2 * L * (fmax - 7.5 / 4))
    assert 0.0 <= w[3] < 0.005
    assert np.all(f <= fmax + 1e-12)
    # more collective than the rotors can give: clipped
    allocate4(100.0, 0.0, 0.0, 0.0, L, D, 0.0, fmax, f, tmp)
    np.testing.assert_allclose(f, fmax)


@pytest.mark.parametrize("pair_a,pair_b,idle", [(0, 2, 3), (0, 2, 1), (1, 3, 2), (1, 3, 0)])
def test_three_rotor_allocation_keeps_collective_and_clips_the_torque(pair_a, pair_b, idle):
    f = np.zeros(4)
    got = allocate_pair(5.0, 0.1, pair_a, pair_b, idle, L, 0.0, 4.0, f)
    assert got == pytest.approx(0.1)
    assert f.sum() == pytest.approx(5.0)
    assert L * (f[pair_b] - f[pair_a]) == pytest.approx(0.1)
    assert f[idle] == 0.0
    got = allocate_pair(5.0, 5.0, pair_a, pair_b, idle, L, 0.0, 4.0, f)
    assert f.sum() == pytest.approx(5.0)            # vertical force first
    assert got < 5.0 and max(f) <= 4.0 + 1e-12 and min(f) >= 0.0


def test_three_rotor_allocation_gives_the_idle_rotor_what_it_is_asked_and_keeps_collective():
    f = np.zeros(4)
    got = allocate_pair(5.0, 0.1, 0, 2, 3, L, 0.0, 4.0, f, 0.2)
    assert f[3] == pytest.approx(0.2) and f.sum() == pytest.approx(5.0)
    assert got == pytest.approx(0.1) and L * (f[2] - f[0]) == pytest.approx(0.1)
    allocate_pair(5.0, 0.1, 0, 2, 3, L, 0.05, 4.0, f, -1.0)   # below the floor: the floor
    assert f[3] == pytest.approx(0.05) and f.sum() == pytest.approx(5.0)


@pytest.mark.parametrize("pair_a,pair_b,idle", [(0, 2, 3), (1, 3, 0)])
def test_three_rotor_allocation_moves_the_collective_for_its_torque_share(pair_a, pair_b, idle):
    fmin, fmax = 0.0, 4.0
    f = np.zeros(4)
    tau = 0.4                                       # N m: a differential of tau / (2 L) = 0.78 N
    diff = tau / (2 * L)
    # the differential fits: the share changes nothing
    for share in (0.0, 0.5, 1.0):
        got = allocate_pair(5.0, tau, pair_a, pair_b, idle, L, fmin, fmax, f, 0.0, share)
        assert got == pytest.approx(tau)
        assert f.sum() == pytest.approx(5.0)
    # the collective at the top (7.6 N of 8): the collective first leaves 0.2 N of differential ...
    got0 = allocate_pair(7.6, tau, pair_a, pair_b, idle, L, fmin, fmax, f, 0.0, 0.0)
    assert got0 == pytest.approx(2 * L * 0.2) and f.sum() == pytest.approx(7.6)
    # ... half of it first: the mean moves down to make room for half the differential ...
    got = allocate_pair(7.6, tau, pair_a, pair_b, idle, L, fmin, fmax, f, 0.0, 0.5)
    assert got == pytest.approx(0.5 * tau)
    assert f.sum() == pytest.approx(2 * (fmax - 0.5 * diff))
    # ... all of it first: the whole torque, the collective gives way
    got = allocate_pair(7.6, tau, pair_a, pair_b, idle, L, fmin, fmax, f, 0.0, 1.0)
    assert got == pytest.approx(tau) and f.sum() == pytest.approx(2 * (fmax - diff))
    assert max(f) <= fmax + 1e-12 and min(f) >= fmin - 1e-12
    # at the bottom the mean moves up; the sign of the torque is kept
    got = allocate_pair(0.2, -tau, pair_a, pair_b, idle, L, fmin, fmax, f, 0.0, 1.0)
    assert got == pytest.approx(-tau) and f.sum() == pytest.approx(2 * diff)
    assert min(f) >= fmin - 1e-12
    # more than the rotors can give: the largest differential, mean at mid-range
    got = allocate_pair(7.6, 50.0, pair_a, pair_b, idle, L, fmin, fmax, f, 0.0, 1.0)
    assert got == pytest.approx(2 * L * 0.5 * (fmax - fmin)) and f.sum() == pytest.approx(fmax + fmin)
    assert f[idle] == 0.0


@pytest.mark.parametrize("lost", [1, 2, 3, 4])
def test_exact_three_rotor_allocation_inverts_eq2_without_the_lost_rotor(lost):
    """The paper's law asks for (uf, tp, tq, tr) with one torque coupled to the others
    (laws/paper_ft.py _paper_wrench); allocate3 gives it back exactly with rotor `lost` off."""
    from autopilot.laws.paper_ft import _paper_wrench
    wrench = np.zeros(4)
    _paper_wrench(4.9, 0.02, 0.004, lost, L, D, wrench)
    f = np.full(4, np.nan)
    allocate3(wrench, lost, L, D, 0.0, 5.0, f)
    assert f[lost - 1] == 0.0 and np.all(f >= 0.0)
    np.testing.assert_allclose(_wrench(f), wrench, rtol=1e-9, atol=1e-12)
    # clipped to the rotor limits when it cannot be met
    allocate3(np.array([30.0, 0.0, 0.0, 0.0]), lost, L, D, 0.1, 2.0, f)
    assert f[lost - 1] == 0.0 and all(0.1 <= f[i] <= 2.0 for i in range(4) if i != lost - 1)


def test_thrust_to_speed_is_eq3_inverse_with_limits():
    w = np.zeros(4)
    thrust_to_speed(np.array([B * 200.0 ** 2, 0.0, -1.0, 1e6]), B, 10.0, 400.0, w)
    np.testing.assert_allclose(w, [200.0, 10.0, 10.0, 400.0])


def test_ntsmc_axis_holds_the_surface_and_reaches_it():
    # on S = 0 the equivalent control keeps S' = 0; off it the reaching law points back
    beta, ratio = 2.0, 5 / 3
    e, ev = 0.3, 0.2
    acc, s = ntsmc_axis(e, ev, 0.0, beta, ratio, 0.0, 0.0, 20.0, 0.2)
    sdot = ev + ratio / beta * abs(ev) ** (ratio - 1) * acc
    assert sdot == pytest.approx(0.0, abs=1e-12)
    acc2, s2 = ntsmc_axis(e, ev, 0.0, beta, ratio, 1.0, 2.0, 20.0, 0.2)
    assert s2 > 0 and acc2 < acc


def test_outer_loop_inverts_the_thrust_direction_of_eq1():
    pos = np.array([1.0, -0.5, 2.0]); vel = np.zeros(3)
    ref = np.zeros(9); ref[2] = 2.0
    out = np.zeros(10)
    for psi in (0.0, 0.7, -2.5):
        outer_loop(pos, vel, ref, np.zeros(3), np.zeros(3), psi, PRM, out)
        phi_d, theta_d = out[0], out[1]
        n = np.zeros(3)
        md.thrust_dir(phi_d, theta_d, psi, n)
        a = out[3:6]
        t = np.array([a[0], a[1], a[2] + 9.81])
        h = math.hypot(t[0], t[1]); hmax = t[2] * math.tan(PRM[pp.I_NT_TILT_MAX])
        if h > hmax:
            t[:2] *= hmax / h
        np.testing.assert_allclose(n, t / np.linalg.norm(t), atol=1e-9)
        # the error is +x/-y, so the thrust must lean toward -x/+y
        assert n[0] < 0 and n[1] > 0


def test_attitude_loop_torques_oppose_the_error_and_cancel_the_model():
    eul = np.array([0.1, -0.05, 0.2]); om = np.zeros(3)
    tau = np.zeros(3); tmp = np.zeros(12)
    attitude_loop(eul, om, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), NOMINAL_J, PRM, tau, tmp)
    assert tau[0] < 0 and tau[1] > 0 and tau[2] < 0


def _euler_rate_matrix(phi, theta):
    """W(eta) of eq. 1: eta' = W omega (ZYX Euler angles), written out here."""
    return np.array([[1.0, math.sin(phi) * math.tan(theta), math.cos(phi) * math.tan(theta)],
                     [0.0, math.cos(phi), -math.sin(phi)],
                     [0.0, math.sin(phi) / math.cos(theta), math.cos(phi) / math.cos(theta)]])


@pytest.mark.parametrize("eul", [(0.0, 0.0, 0.0), (0.2, -0.15, 1.0)])
def test_attitude_loop_on_its_target_cancels_the_drag_and_gyroscopic_torques(eul):
    """On the target with the desired angles moving as the body turns at a constant rate
    (no error, no error rate, eta_d'' = d/dt (W(eta) omega) at omega' = 0), the commanded
    body acceleration is zero and the torque is what holds the rates against eq. 1's drag
    and gyroscopic terms: tau = kr omega + omega x J omega."""
    eul = np.array(eul)
    om = np.array([0.7, -0.4, 2.5])
    eul_dot = _euler_rate_matrix(*eul[:2]) @ om
    h = 1e-6                                  # eta'' along eta' at constant omega, central difference
    eul_acc = (_euler_rate_matrix(*(eul[:2] + h * eul_dot[:2])) @ om
               - _euler_rate_matrix(*(eul[:2] - h * eul_dot[:2])) @ om) / (2 * h)
    tau = np.zeros(3); tmp = np.zeros(12)
    attitude_loop(eul, om, eul, eul_dot, eul_acc, np.zeros(3), NOMINAL_J, PRM, tau, tmp)
    J = np.diag([PRM[pp.I_MDL_IXX], PRM[pp.I_MDL_IYY], PRM[pp.I_MDL_IZZ]])
    expected = PRM[pp.I_MDL_KR] * om + np.cross(om, J @ om)
    assert np.linalg.norm(expected) > 1e-3                  # a real torque to cancel
    np.testing.assert_allclose(tau, expected, rtol=1e-6, atol=1e-9)
    # an inner-loop disturbance estimate is taken out on top: tau -= J g_hat
    g_hat = np.array([0.3, -0.2, 0.1])
    attitude_loop(eul, om, eul, eul_dot, eul_acc, g_hat, NOMINAL_J, PRM, tau, tmp)
    np.testing.assert_allclose(tau, expected - J @ g_hat, rtol=1e-6, atol=1e-9)


def test_reference_respects_speed_and_acceleration_limits():
    ref = np.zeros(9); tgt = np.array([10.0, 0.0, 3.0])
    vmax = []
    for _ in range(10000):
        ref_step(ref, tgt, 1.0, 0.5, 2.0, 1.2, 0.002)
        assert math.hypot(ref[3], ref[4]) <= 1.0 + 1e-9
        assert abs(ref[5]) <= 0.5 + 1e-9
        assert np.linalg.norm(ref[6:9]) <= 2.0 + 1e-9
        vmax.append(ref[3])
    assert max(vmax) == pytest.approx(1.0, rel=1e-3)
    np.testing.assert_allclose(ref[:3], tgt, atol=0.05)
