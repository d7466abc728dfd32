"""Physics of the simulated quadrotor: eq. 1 (body), eq. 2 (mixer), eq. 3, eq. 4 (rotor lag)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sitl_plant.airframe import default_airframe
from sitl_plant.disturbances import torque_params, wind_params
from sitl_plant.dynamics import (S_P, S_PHI, S_PSI, S_Q, S_R, S_THETA, S_VZ, S_X, S_Y, S_Z,
                                 U_F, U_TP, U_TQ, U_TR, mixer_matrix, rotor_thrusts, rotor_wrench)
from sitl_plant.world import World, plant_derivative

AF = default_airframe()
W_HOVER = math.sqrt(AF.m * AF.g / (4 * AF.b))


def airborne_state(z=5.0, **kw):
    s = np.zeros(12)
    s[S_Z] = z
    names = dict(x=0, y=1, z=2, vx=3, vy=4, vz=5, phi=6, theta=7, psi=8, p=9, q=10, r=11)
    for k, v in kw.items():
        s[names[k]] = v
    return s


def test_hover_speed_is_198():
    assert W_HOVER == pytest.approx(197.93, abs=0.01)
    assert AF.hover_rotor_speed == pytest.approx(W_HOVER)


def test_hover_holds_10_s_within_1_mm():
    world = World(AF, seed=0, noise_scale=0.0, initial_state=airborne_state(5.0),
                  initial_rotor_speed=[W_HOVER] * 4)
    cmd = np.full(4, W_HOVER)
    for _ in range(10):
        world.advance(cmd, 1000)
        s = world.state
        assert abs(s[S_Z] - 5.0) < 1e-3
        assert np.all(np.abs(s[[S_X, S_Y]]) < 1e-3)
        assert np.all(np.abs(s[S_PHI:S_PSI + 1]) < 1e-9)
    assert world.t == pytest.approx(10.0)
    assert not world.crashed and not world.on_ground


def test_free_fall_with_linear_drag_matches_analytic():
    z0 = 2000.0
    world = World(AF, seed=0, noise_scale=0.0, initial_state=airborne_state(z0))
    m, g, kt = AF.m, AF.g, AF.kt
    for _ in range(10):
        world.advance([0, 0, 0, 0], 1000)
        t = world.t
        z_exact = z0 - (m * g / kt) * t + (m * m * g / kt ** 2) * (1 - math.exp(-kt * t / m))
        vz_exact = -(m * g / kt) * (1 - math.exp(-kt * t / m))
        s = world.state
        assert s[S_Z] == pytest.approx(z_exact, abs=1e-8)
        assert s[S_VZ] == pytest.approx(vz_exact, abs=1e-10)
    assert s[S_Z] < z0 - 400  # it really fell for 10 s


# expected sign of (p, q, r) after raising rotor i's thrust, from the columns of eq. 2:
# f1 -> (tau_p, tau_q, tau_r) = (0, -l, d); f2 -> (-l, 0, -d); f3 -> (0, l, d); f4 -> (l, 0, -d)
@pytest.mark.parametrize("rotor, expected_sign", [
    (1, (0, -1, +1)), (2, (-1, 0, -1)), (3, (0, +1, +1)), (4, (+1, 0, -1))])
def test_single_rotor_thrust_step_turns_as_eq2_says(rotor, expected_sign):
    world = World(AF, seed=0, noise_scale=0.0, initial_state=airborne_state(10.0),
                  initial_rotor_speed=[W_HOVER] * 4)
    cmd = np.full(4, W_HOVER)
    cmd[rotor - 1] = 1.2 * W_HOVER
    world.advance(cmd, 100)  # 0.1 s
    rates = world.state[S_P:S_R + 1]
    column = mixer_matrix(AF.l, AF.d)[1:, rotor - 1]
    np.testing.assert_array_equal(np.sign(column), expected_sign)
    for axis in range(3):
        if expected_sign[axis] == 0:
            # no direct torque; only the small gyroscopic coupling -q r (Izz - Iyy) etc.
            assert abs(rates[axis]) < 0.01 * np.max(np.abs(rates))
        else:
            assert np.sign(rates[axis]) == expected_sign[axis]
            assert abs(rates[axis]) > 1e-3


def test_mixer_matches_eq2_columns():
    l, d = AF.l, AF.d
    w = np.array([190.0, 200.0, 210.0, 220.0])
    f = np.empty(4)
    rotor_thrusts(w, np.ones(4), AF.b, f)
    np.testing.assert_allclose(f, AF.b * w ** 2, rtol=1e-15)
    u = np.empty(4)
    rotor_wrench(w, np.ones(4), AF.as_array(), u)
    expected = (f[0] * np.array([1, 0, -l, d]) + f[1] * np.array([1, -l, 0, -d])
                + f[2] * np.array([1, 0, l, d]) + f[3] * np.array([1, l, 0, -d]))
    np.testing.assert_allclose(u, expected, rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(u, mixer_matrix(l, d) @ f, rtol=1e-14, atol=1e-16)


@pytest.mark.parametrize("lost", [1, 2, 3, 4])
def test_total_rotor_loss_zeroes_its_thrust_and_torque_only(lost):
    params = AF.as_array()
    w = np.array([205.0, 195.0, 215.0, 185.0])
    eff = np.ones(4)
    f_healthy, f_fault = np.empty(4), np.empty(4)
    u_healthy, u_fault = np.empty(4), np.empty(4)
    rotor_thrusts(w, eff, AF.b, f_healthy)
    rotor_wrench(w, eff, params, u_healthy)
    eff[lost - 1] = 0.0
    rotor_thrusts(w, eff, AF.b, f_fault)
    rotor_wrench(w, eff, params, u_fault)
    assert f_fault[lost - 1] == 0.0
    others = [i for i in range(4) if i != lost - 1]
    np.testing.assert_array_equal(f_fault[others], f_healthy[others])
    # the wrench lost is exactly rotor k's column of eq. 2 times its thrust (incl. yaw torque)
    column = mixer_matrix(AF.l, AF.d)[:, lost - 1]
    np.testing.assert_allclose(u_healthy - u_fault, column * f_healthy[lost - 1], rtol=1e-12, atol=1e-15)
    # and the wrench left is what the three others make
    np.testing.assert_allclose(u_fault, mixer_matrix(AF.l, AF.d)[:, others] @ f_healthy[others],
                               rtol=1e-12, atol=1e-15)


def test_lost_propeller_motor_still_spins_and_reports_speed():
    world = World(AF, seed=0, noise_scale=0.0, initial_state=airborne_state(50.0),
                  initial_rotor_speed=[W_HOVER] * 4)
    world.fail_rotor(2)
    cmd = np.array([W_HOVER, 300.0, W_HOVER, W_HOVER])
    world.advance(cmd, 500)
    assert world.rotor_speed[1] == pytest.approx(300.0, rel=1e-9)
    assert world.truth()[13] == pytest.approx(300.0, rel=1e-9)
    np.testing.assert_array_equal(world.rotor_effectiveness, [1, 0, 1, 1])
    world.restore_rotor(2)
    np.testing.assert_array_equal(world.rotor_effectiveness, [1, 1, 1, 1])
    with pytest.raises(ValueError):
        world.fail_rotor(5)
    with pytest.raises(ValueError):
        world.set_rotor_effectiveness(1, 1.5)


def test_losing_rotor_2_in_hover_rolls_and_yaws_positive():
    """Without rotor 2: tau_p = l f4 > 0 and tau_r = d (f1 + f3 - f4) > 0."""
    world = World(AF, seed=0, noise_scale=0.0, initial_state=airborne_state(50.0),
                  initial_rotor_speed=[W_HOVER] * 4)
    world.fail_rotor(2)
    world.advance(np.full(4, W_HOVER), 50)
    s = world.state
    assert s[S_P] > 0 and s[S_R] > 0 and abs(s[S_Q]) < 0.01 * s[S_P]
    assert s[S_VZ] < 0  # only 3/4 of the hover thrust


def test_rotor_lag_reaches_63_percent_at_tau():
    world = World(AF, seed=0, noise_scale=0.0)  # resting on the ground, rotors at 0
    step = 150.0  # thrust 4 b w^2 = 2.8 N < weight: stays on the ground
    n_tau = int(round(AF.tau * world.physics_rate_hz))
    world.advance(np.full(4, step), n_tau)
    assert world.t == pytest.approx(AF.tau)
    np.testing.assert_allclose(world.rotor_speed / step, 1 - math.exp(-1), rtol=0.01)
    np.testing.assert_allclose(world.rotor_speed / step, 1 - math.exp(-1), rtol=1e-12)  # exact
    world.advance(np.full(4, step), 1000)
    np.testing.assert_allclose(world.rotor_speed, step, rtol=1e-9)
    assert world.on_ground and world.state[S_Z] == 0.0


def test_rotor_gain_and_limits():
    af = AF.replace(K=0.9)
    world = World(af, seed=0, noise_scale=0.0)
    world.advance([100.0, 1000.0, -50.0, float("nan")], 2000)
    np.testing.assert_allclose(world.rotor_speed, [90.0, 0.9 * af.w_max, af.w_min, af.w_min], atol=1e-9)
    world = World(AF.replace(K=1.5), seed=0, noise_scale=0.0, initial_state=airborne_state(1e4))
    world.advance([380.0] * 4, 2000)
    np.testing.assert_allclose(world.rotor_speed, AF.w_max, atol=1e-9)  # K w_cmd clipped too


def test_rk4_matches_solve_ivp_on_a_tumbling_flight():
    """16-state RK4 path (exact rotor lag + body RK4) vs DOP853 on the same ODE, 5 s."""
    params = AF.as_array()
    wind = wind_params("constant", force=(0.05, -0.03, 0.02))
    torque = torque_params(const=(0.001, -0.002, 0.0005), amplitude=(0.01, 0.01, 0.005),
                           omega=(2.0, 3.0, 1.0), phase=(0.0, 1.0, 2.0))
    eff = np.array([1.0, 0.0, 1.0, 1.0])   # rotor 2 lost: a spinning, tumbling vehicle
    cmd = np.array([215.0, 240.0, 230.0, 205.0])
    w0 = np.array([150.0, 150.0, 250.0, 180.0])
    s0 = airborne_state(1000.0, vx=1.0, vy=-2.0, vz=0.5, phi=0.3, theta=-0.2, psi=1.0,
                        p=4.0, q=-3.0, r=6.0)
    turb = np.zeros(3)

    def rhs(t, x):
        out = np.empty(16)
        plant_derivative(t, x, cmd, eff, params, wind, torque, turb, out)
        return out

    t_eval = np.arange(1, 51) * 0.1
    ref = solve_ivp(rhs, (0.0, 5.0), np.concatenate([s0, w0]), method="DOP853",
                    rtol=1e-12, atol=1e-12, t_eval=t_eval)
    assert ref.success
    assert np.max(np.abs(ref.y[S_THETA])) < math.radians(80)
    assert np.max(np.abs(ref.y[S_P:S_R + 1])) > 3.0  # really tumbling

    world = World(AF, seed=0, noise_scale=0.0, initial_state=s0, initial_rotor_speed=w0)
    world.set_wind(wind)
    world.set_disturbance_torque(torque)
    world.set_rotor_effectiveness(2, 0.0)
    worst = 0.0
    for k in range(len(t_eval)):
        world.advance(cmd, 100)
        assert world.t == pytest.approx(t_eval[k])
        x = np.concatenate([world.state, world.rotor_speed])
        worst = max(worst, np.max(np.abs(x - ref.y[:, k])))
    assert worst < 1e-6, worst
    print(f"max |RK4 - DOP853| over 5 s: {worst:.3e}")
