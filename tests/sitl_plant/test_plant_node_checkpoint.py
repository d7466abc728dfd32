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


def test_later_saves_write_the_two_slots_in_turn_and_a_torn_slot_falls_back_to_the_other(tmp_path):
    w = _world()
    hover = w.nominal_airframe.hover_rotor_speed
    path = tmp_path / "plant.checkpoint"
    ck = checkpoint.Checkpoint(path)
    inode = None
    try:
        for tick in (50, 100, 150):
            w.advance([hover] * 4, 2)
            ck.save(w, tick)
            if inode is None:
                inode = path.stat().st_ino            # the first save replaced the file
        assert path.stat().st_ino == inode            # the later ones wrote in place
        assert sorted(os.listdir(tmp_path)) == ["plant.checkpoint"]
        assert checkpoint.load(path, _world(seed=5)) == (150, None)   # slot 0 (saves 1 and 3)
        raw = bytearray(path.read_bytes())
        raw[checkpoint.HEADER.size + 10] ^= 0xFF      # slot 0 torn, as by a kill while writing
        path.write_bytes(bytes(raw))
        assert checkpoint.load(path, _world(seed=5)) == (100, None)   # slot 1, 0.1 s older
        raw[checkpoint.SLOT_BYTES + checkpoint.HEADER.size + 3] ^= 0xFF
        path.write_bytes(bytes(raw))
        tick, why = checkpoint.load(path, _world(seed=5))
        assert tick is None and "not usable" in why and "checksum" in why
        path.unlink()                                 # removed while the plant runs
        ck.save(w, 200)
        assert checkpoint.load(path, _world(seed=5)) == (200, None)
    finally:
        ck.close()


def test_a_file_of_the_first_format_still_loads_and_a_long_snapshot_is_saved_in_it(tmp_path, monkeypatch):
    a = _world()
    path = tmp_path / "plant.checkpoint"
    path.write_text(json.dumps({"tick": 7, "world": a.snapshot()}))     # plain JSON, round 10
    assert checkpoint.load(path, _world(seed=5)) == (7, None)
    monkeypatch.setattr(checkpoint, "SLOT_BYTES", 64)                   # the snapshot does not fit
    checkpoint.save(path, a, 9)
    assert json.loads(path.read_text())["tick"] == 9
    assert checkpoint.load(path, _world(seed=5)) == (9, None)
