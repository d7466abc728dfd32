"""Sensors: layout, wrapping, noise levels, seeded noise, noiseless mode; CLI selftest."""

import math

import numpy as np
import pytest

from sitl_plant import cli
from sitl_plant.airframe import default_airframe
from sitl_plant.sensors import (DEFAULT_SENSOR_SIGMA, M_PHI, M_PSI, M_W1, M_Z, N_MEAS,
                                wrap_angle)
from sitl_plant.world import World

AF = default_airframe()


def hovering_world(seed=0, noise_scale=1.0, psi=0.0):
    s = np.zeros(12)
    s[2] = 5.0
    s[8] = psi
    return World(AF, seed=seed, noise_scale=noise_scale, initial_state=s,
                 initial_rotor_speed=[AF.hover_rotor_speed] * 4)


def test_noiseless_measure_equals_truth_and_layout():
    world = hovering_world(noise_scale=0.0, psi=3 * math.pi / 2)
    m = world.measure()
    assert m.shape == (N_MEAS,)
    np.testing.assert_array_equal(m, world.truth())
    assert m[M_Z] == 5.0
    assert m[M_PSI] == pytest.approx(-math.pi / 2)  # wrapped to (-pi, pi]
    assert world.state[8] == pytest.approx(3 * math.pi / 2)  # the state is not wrapped
    np.testing.assert_allclose(m[M_W1:], AF.hover_rotor_speed)


def test_wrap_angle():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(2 * math.pi + 0.1) == pytest.approx(0.1)
    assert wrap_angle(-0.1) == -0.1


def test_noise_levels_match_defaults():
    world = hovering_world(seed=4)
    truth = world.truth()
    samples = np.array([world.measure() for _ in range(20000)])
    err = samples - truth
    err[:, M_W1:] /= truth[M_W1:]
    np.testing.assert_allclose(err.std(axis=0), DEFAULT_SENSOR_SIGMA, rtol=0.04)
    assert np.all(np.abs(err.mean(axis=0)) < 4 * DEFAULT_SENSOR_SIGMA / math.sqrt(20000))
    assert DEFAULT_SENSOR_SIGMA[M_PHI] == pytest.approx(math.radians(0.5))


def test_noise_scale_and_seed():
    a = np.array([hovering_world(seed=1, noise_scale=2.0).measure() for _ in range(1)])
    w1, w2, w3 = hovering_world(seed=1), hovering_world(seed=1), hovering_world(seed=2)
    m1 = np.array([w1.measure() for _ in range(50)])
    m2 = np.array([w2.measure() for _ in range(50)])
    m3 = np.array([w3.measure() for _ in range(50)])
    np.testing.assert_array_equal(m1, m2)
    assert not np.array_equal(m1, m3)
    truth = w1.truth()
    np.testing.assert_allclose(a[0] - truth, 2.0 * (m1[0] - truth), rtol=1e-9, atol=1e-12)


def test_cli_selftest_and_help(capsys):
    assert cli.main(["selftest", "--duration", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "final state" in out and "OK" in out
    with pytest.raises(SystemExit) as exc:
        cli.main(["--help"])
    assert exc.value.code == 0
