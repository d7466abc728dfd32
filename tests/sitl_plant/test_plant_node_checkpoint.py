"""The plant's checkpoint (sitl_plant/node/checkpoint.py, World.snapshot / restore): a plant
started again goes on from the saved world; a bad file is reported, never raised."""
import json
import os

import numpy as np

from sitl_plant.airframe import default_airframe
from sitl_plant.node import checkpoint
from sitl_plant.world import World, initial_conditions


def _world(seed=3):
    af = default_airframe()
    state, w = initial_conditions(af, (0.0, 0.0, 2.5), True)
    return World(af, seed=seed, initial_state=state, initial_rotor_speed=w)


def test_a_new_world_goes_on_from_the_saved_one(tmp_path):
    a = _world()
    hover = a.nominal_airframe.hover_rotor_speed
    a.set_rotor_effectiveness(2, 0.3)
    a.set_paper_wind()
    for _ in range(300):
        a.advance([hover * 1.01] * 4, 2)
    path = tmp_path / "plant.checkpoint"
    checkpoint.save(path, a, 300)
    b = _world(seed=99)                                  # a fresh process, other noise
    tick, why = checkpoint.load(path, b)
    assert (tick, why) == (300, None)
    assert np.array_equal(b.state, a.state) and np.array_equal(b.rotor_speed, a.rotor_speed)
    assert np.array_equal(b.rotor_effectiveness, a.rotor_effectiveness) and b.t == a.t
    assert np.array_equal(b.wind_params, a.wind_params)
    for w in (a, b):
        w.advance([hover] * 4, 20)
    assert np.array_equal(b.state, a.state)              # the physics goes on identically
    assert sorted(os.listdir(tmp_path)) == ["plant.checkpoint"]


def test_missing_or_bad_checkpoints(tmp_path):
    w = _world()
    before = w.state
    assert checkpoint.load(tmp_path / "none", w) == (None, None)
    bad = tmp_path / "bad"
    for text in ("{not json", json.dumps({"tick": 5}), json.dumps({"tick": 5, "world": {"state": [1, 2]}})):
        bad.write_text(text)
        tick, why = checkpoint.load(bad, w)
        assert tick is None and "not usable" in why
    assert np.array_equal(w.state, before)               # nothing half restored
