"""Wind forms, windows, turbulence (seeded Gauss-Markov), torque disturbance, model error."""

import math

import numpy as np
import pytest

from sitl_plant.airframe import default_airframe
from sitl_plant.disturbances import (disturbance_torque, draw_model_error,
                                     paper_failure_torque_params, paper_wind_params,
                                     torque_params, turbulence_step, wind_force, wind_params)
from sitl_plant.dynamics import S_Z
from sitl_plant.world import World

AF = default_airframe()


def force_at(params, t):
    out = np.empty(3)
    wind_force(params, t, out)
    return out


def test_paper_wind_form_and_window():
    p = paper_wind_params()
    for t in [40.0, 42.5, 49.99]:
        s = 0.1 * math.sin(t) + 0.1 * math.cos(t)
        np.testing.assert_allclose(force_at(p, t), [0.25 + s, -0.25 - s, 0.0], rtol=1e-15)
    np.testing.assert_array_equal(force_at(p, 39.999), 0.0)
    np.testing.assert_array_equal(force_at(p, 50.0), 0.0)  # [t_on, t_off)
    np.testing.assert_allclose(force_at(paper_wind_params(amplitude=2.0), 45.0),
                               2.0 * force_at(p, 45.0), rtol=1e-15)


def test_constant_wind_and_window():
    p = wind_params("constant", force=(0.1, -0.2, 0.3), amplitude=0.5, t_on=1.0, t_off=2.0)
    np.testing.assert_allclose(force_at(p, 1.5), [0.05, -0.1, 0.15])
    np.testing.assert_array_equal(force_at(p, 0.5), 0.0)
    np.testing.assert_array_equal(force_at(wind_params("off"), 1.5), 0.0)
    with pytest.raises(ValueError):
        wind_params("gale")


def test_constant_wind_pushes_the_hovering_vehicle_with_drag_limit():
    s0 = np.zeros(12)
    s0[S_Z] = 50.0
    w_h = AF.hover_rotor_speed
    world = World(AF, seed=0, noise_scale=0.0, initial_state=s0, initial_rotor_speed=[w_h] * 4)
    world.set_wind_constant((0.03, 0.0, 0.0))
    world.advance([w_h] * 4, 2000)
    t = world.t
    vx_exact = (0.03 / AF.kt) * (1 - math.exp(-AF.kt * t / AF.m))
    assert world.state[3] == pytest.approx(vx_exact, rel=1e-9)


def test_disturbance_torque_form_and_paper_default():
    p = torque_params(const=(0.1, 0.0, -0.1), amplitude=(0.0, 0.2, 0.0), omega=(0.0, 2.0, 0.0),
                      phase=(0.0, 0.5, 0.0), t_on=1.0, t_off=3.0)
    out = np.empty(3)
    disturbance_torque(p, 2.0, out)
    np.testing.assert_allclose(out, [0.1, 0.2 * math.sin(4.5), -0.1])
    disturbance_torque(p, 3.0, out)
    np.testing.assert_array_equal(out, 0.0)
    d = paper_failure_torque_params()
    disturbance_torque(d, 7.99, out)
    np.testing.assert_array_equal(out, 0.0)
    disturbance_torque(d, 10.0, out)
    np.testing.assert_allclose(out, [0.01 * math.sin(10), 0.01 * math.cos(10), 0.01 * math.sin(10)])


def test_turbulence_gauss_markov_statistics():
    rng = np.random.default_rng(5)
    sigma, tau, dt, n = np.array([0.5, 0.2, 0.1]), 0.05, 1e-3, 200_000
    p = wind_params("off", turbulence_sigma=sigma, turbulence_tau=tau)
    normals = rng.standard_normal((n, 3))
    force = np.zeros(3)
    samples = np.empty((n, 3))
    for k in range(n):
        turbulence_step(force, p, normals[k], dt)
        samples[k] = force
    np.testing.assert_allclose(samples[2000:].std(axis=0), sigma, rtol=0.06)
    x = samples[2000:, 0]
    lag = int(tau / dt)
    rho = np.corrcoef(x[:-lag], x[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1), abs=0.05)


def turbulence_run(seed):
    s0 = np.zeros(12)
    s0[S_Z] = 100.0
    world = World(AF, seed=seed, noise_scale=0.0, initial_state=s0)
    world.set_turbulence(0.3, 0.5)
    forces = []
    for _ in range(200):
        world.advance([AF.hover_rotor_speed] * 4, 5)
        forces.append(world.turbulence_force)
    return np.array(forces), world.state


def test_turbulence_is_seeded():
    f1, s1 = turbulence_run(11)
    f2, s2 = turbulence_run(11)
    f3, s3 = turbulence_run(12)
    np.testing.assert_array_equal(f1, f2)
    np.testing.assert_array_equal(s1, s2)
    assert not np.array_equal(f1, f3)
    assert np.all(np.std(f1, axis=0) > 0.01)


def test_model_error_zero_is_identity():
    assert draw_model_error(AF, 0.0, np.random.default_rng(1)) is AF
    world = World(AF, seed=1, model_error=0.0)
    assert world.true_airframe == AF == world.nominal_airframe


def test_model_error_respects_bounds_and_is_seeded():
    e = 0.7
    lo = lambda s: 1 - s
    hi = lambda s: 1 + s
    for seed in range(300):
        t = draw_model_error(AF, e, np.random.default_rng(seed))
        for name in ("Ixx", "Iyy", "Izz"):
            r = getattr(t, name) / getattr(AF, name)
            assert lo(e) * lo(e / 7) <= r <= hi(e) * hi(e / 7)
        # the common factor cancels: axes differ by the small per-axis factor only
        assert lo(e / 7) / hi(e / 7) <= (t.Ixx / AF.Ixx) / (t.Iyy / AF.Iyy) <= hi(e / 7) / lo(e / 7)
        for name, spread in (("kt", e), ("kr", e), ("m", e / 3.5), ("b", e / 7), ("d", e / 7)):
            r = getattr(t, name) / getattr(AF, name)
            assert lo(spread) <= r <= hi(spread), name
        for name in ("g", "l", "w_min", "w_max", "tau", "K"):
            assert getattr(t, name) == getattr(AF, name)
    a = draw_model_error(AF, e, np.random.default_rng(3))
    b = draw_model_error(AF, e, np.random.default_rng(3))
    c = draw_model_error(AF, e, np.random.default_rng(4))
    assert a == b and a != c
    assert World(AF, seed=9, model_error=e).true_airframe == World(AF, seed=9, model_error=e).true_airframe
    with pytest.raises(ValueError):
        draw_model_error(AF, 1.5, np.random.default_rng(0))


def test_model_error_spread_is_used():
    ratios = np.array([draw_model_error(AF, 0.7, np.random.default_rng(s)).kt / AF.kt
                       for s in range(300)])
    assert ratios.min() < 0.45 and ratios.max() > 1.55
