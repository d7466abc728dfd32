"""Determinism: same seed, same run (noise, turbulence, model error); other seed differs."""

import numpy as np

from sitl_plant.airframe import default_airframe
from sitl_plant.dynamics import S_Z
from sitl_plant.world import World

AF = default_airframe()
W_HOVER = AF.hover_rotor_speed


def run(seed, n=2000, chunk=None):
    s0 = np.zeros(12)
    s0[S_Z] = 5.0
    world = World(AF, seed=seed, model_error=0.7, noise_scale=1.0, initial_state=s0,
                  initial_rotor_speed=[W_HOVER] * 4)
    world.set_paper_wind(t_on=0.5, t_off=1.5)
    world.set_turbulence(0.2, 0.5)
    world.set_paper_failure_torque(t_on=1.0)
    meas, states = [], []
    k = 0
    while k < n:
        cmd = W_HOVER + 5.0 * np.sin(0.1 * (k // 10) + np.arange(4))  # held for 10 steps
        step = 1 if chunk is None else chunk
        world.advance(cmd, step)
        k += step
        meas.append(world.measure())
        states.append(world.state)
    return np.array(meas), np.array(states), world


def test_same_seed_identical_trajectory_with_noise():
    m1, s1, w1 = run(42)
    m2, s2, w2 = run(42)
    np.testing.assert_array_equal(m1, m2)
    np.testing.assert_array_equal(s1, s2)
    assert w1.true_airframe == w2.true_airframe


def test_different_seed_differs():
    m1, s1, w1 = run(42)
    m2, s2, w2 = run(43)
    assert not np.array_equal(m1, m2)
    assert not np.array_equal(s1, s2)
    assert w1.true_airframe != w2.true_airframe
    assert w1.nominal_airframe == w2.nominal_airframe == AF


def test_chunked_advance_equals_single_steps():
    _, s_single, _ = run(7, n=1000)
    _, s_chunk, _ = run(7, n=1000, chunk=10)
    np.testing.assert_array_equal(s_single[9::10], s_chunk)
