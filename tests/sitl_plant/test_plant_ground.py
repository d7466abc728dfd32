"""Ground contact: resting, crash on hard or tilted touchdown, gentle landing, lift-off."""

import math

import numpy as np
import pytest

from sitl_plant.airframe import default_airframe
from sitl_plant.dynamics import S_PHI, S_VZ, S_X, S_Y, S_Z
from sitl_plant.world import DEFAULT_CRASH_SPEED, World

AF = default_airframe()
W_HOVER = AF.hover_rotor_speed


def state_at(z, phi=0.0):
    s = np.zeros(12)
    s[S_Z] = z
    s[S_PHI] = phi
    return s


def test_resting_vehicle_stays_exactly_put_for_10_s():
    world = World(AF, seed=3, noise_scale=0.0)
    assert world.on_ground
    world.set_wind_constant((0.3, -0.2, 0.0))  # pushes sideways: no drift on the ground
    start = world.state
    cmd = np.array([150.0, 120.0, 170.0, 100.0])  # below hover, unequal: torques, no lift
    for _ in range(10):
        world.advance(cmd, 1000)
        np.testing.assert_array_equal(world.state, start)
        assert world.on_ground and not world.crashed
    assert world.t == pytest.approx(10.0)


def test_drop_from_3_m_is_a_crash_and_stays_down():
    world = World(AF, seed=0, noise_scale=0.0, initial_state=state_at(3.0))
    world.advance([0.0] * 4, 1000)
    expected_speed = math.sqrt(2 * AF.g * 3.0)
    assert world.crashed
    assert "vertical speed" in world.crash_reason
    assert f"{expected_speed:.1f}" in world.crash_reason or "7.6" in world.crash_reason
    frozen = world.state
    assert frozen[S_Z] == 0.0
    world.advance([AF.w_max] * 4, 3000)  # full throttle: a crashed vehicle does not take off
    np.testing.assert_array_equal(world.state, frozen)
    assert world.crashed and world.on_ground
    np.testing.assert_allclose(world.rotor_speed, AF.w_max)  # motors still follow commands


def test_gentle_landing_is_not_a_crash_and_vehicle_rests_then_lifts_off():
    w_sink = W_HOVER * math.sqrt(0.95)  # 95 % of the weight: 0.49 m/s^2 down
    world = World(AF, seed=0, noise_scale=0.0, initial_state=state_at(0.5),
                  initial_rotor_speed=[w_sink] * 4)
    speeds = []
    for _ in range(3000):
        world.step([w_sink] * 4)
        speeds.append(-world.state[S_VZ])
        if world.on_ground:
            break
    assert world.on_ground and not world.crashed and world.crash_reason == ""
    assert 0.5 < max(speeds) < DEFAULT_CRASH_SPEED
    rest = world.state
    world.advance([w_sink] * 4, 2000)
    np.testing.assert_array_equal(world.state, rest)
    world.advance([1.1 * W_HOVER] * 4, 500)  # more thrust than weight: lifts off
    assert not world.on_ground and world.state[S_Z] > 0.05 and not world.crashed


def test_tilted_touchdown_is_a_crash():
    world = World(AF, seed=0, noise_scale=0.0, initial_state=state_at(0.02, phi=math.radians(70)))
    world.advance([0.0] * 4, 500)
    assert world.crashed and "tilted" in world.crash_reason


def test_tilt_in_the_air_is_allowed():
    world = World(AF, seed=0, noise_scale=0.0, initial_state=state_at(100.0, phi=math.radians(85)))
    world.advance([W_HOVER] * 4, 200)
    assert not world.crashed and not world.on_ground


def test_crash_speed_is_configurable():
    world = World(AF, seed=0, noise_scale=0.0, initial_state=state_at(3.0), crash_speed=10.0)
    world.advance([0.0] * 4, 1000)
    assert world.on_ground and not world.crashed
    world.reset(state_at(2.0))
    assert not world.on_ground and world.t == 0.0
    world.advance([0.0] * 4, 1000)
    assert not world.crashed  # 6.3 m/s < 10 m/s


def test_position_is_kept_on_touchdown():
    s = state_at(1.0)
    s[S_X], s[S_Y] = 2.0, -1.0
    world = World(AF, seed=0, noise_scale=0.0, initial_state=s)
    world.advance([0.0] * 4, 1000)
    assert world.state[S_X] == pytest.approx(2.0) and world.state[S_Y] == pytest.approx(-1.0)


def test_a_reboot_puts_the_crashed_vehicle_back_whole_and_keeps_the_sim_settings():
    world = World(AF, seed=0, noise_scale=0.0)                  # at rest on the ground, as at start
    boot = world.snapshot()
    world.reset(state_at(3.0))
    world.set_rotor_effectiveness(2, 0.0)
    world.set_wind_constant((0.3, -0.2, 0.0))
    world.advance([0.0] * 4, 1000)
    assert world.crashed
    wind = world.wind_params.copy()
    world.reboot(boot)
    assert not world.crashed and world.on_ground and world.t == 0.0
    np.testing.assert_array_equal(world.state, np.zeros(12))
    assert world.kernel_arrays()["eff"].tolist() == [1.0, 1.0, 1.0, 1.0]      # rotors whole again
    np.testing.assert_array_equal(world.wind_params, wind)                    # SIM_* settings stay
