"""sitl_plant.node.topics: the plant's zenoh topics (the true world, the state-log columns),
their SIM_ZEN_* rates, the values they carry (a fake session records them)."""
import json
from types import SimpleNamespace

import numpy as np

from ftsitl.topics.schema import Decoder
from sitl_plant.airframe import default_airframe
from sitl_plant.disturbances import disturbance_torque, wind_force
from sitl_plant.node.state_log import STATE_LOG_COLUMNS, STATE_LOG_UNITS
from sitl_plant.node.topics import LOG_MESSAGE, SCHEMAS, TEXT_BYTES, PlantTopics
from sitl_plant.sim_params import ZENOH_RATE_PARAMS, SimParams
from sitl_plant.world import World


def make(fake_zenoh):
    af = default_airframe()
    world = World(af, seed=1, initial_state=np.r_[0.0, 0.0, 2.0, np.zeros(9)],
                  initial_rotor_speed=[af.hover_rotor_speed] * 4)
    world.set_paper_wind(1.0, t_on=0.0)
    node = SimpleNamespace(tick=0, speed=0.0, hold_tick=-1, state_rate=0.0, set_speed=None,
                           set_hold_tick=None)
    params = SimParams(world, node)
    node.topics = PlantTopics(fake_zenoh, 2, world, params)
    return world, params, node.topics


def decoded(session, name):
    dec = Decoder(SCHEMAS[name].to_json(2))
    return [row for payload in session.puts.get(f"ftsitl/2/plant/{name}", [])
            for row in dec.decode_all(payload)]


def test_fields_are_the_state_log_columns_with_their_units():
    assert len(STATE_LOG_UNITS) == len(STATE_LOG_COLUMNS)
    truth = SCHEMAS["ground_truth"]
    assert [f.name for f in truth.fields] == list(STATE_LOG_COLUMNS[1:13])
    assert [f.unit for f in truth.fields] == list(STATE_LOG_UNITS[1:13])
    assert set(ZENOH_RATE_PARAMS.values()) == set(SCHEMAS)


def test_each_topic_carries_the_world_before_the_step(fake_zenoh):
    world, _, topics = make(fake_zenoh)
    hover = [default_airframe().hover_rotor_speed] * 4
    world.advance(hover, 2 * 7)
    world.set_rotor_effectiveness(3, 0.25)
    topics.publish(7)
    topics.set.flush()   # (a batch due at a step of samples goes out at the next step)
    gt = decoded(fake_zenoh, "ground_truth")[0]
    assert gt["timestamp_us"] == 7 * 2000
    assert [gt[c] for c in STATE_LOG_COLUMNS[1:13]] == world.state.tolist()
    rot = decoded(fake_zenoh, "rotor_speeds")[0]
    assert [rot[f"w{i}"] for i in range(1, 5)] == world.rotor_speed.tolist()
    assert [rot[f"cmd{i}"] for i in range(1, 5)] == world.rotor_speed_cmd.tolist()
    st = decoded(fake_zenoh, "plant_status")[0]
    assert st["eff3"] == 0.25 and st["eff1"] == 1.0 and st["crashed"] == 0 and st["on_ground"] == 0
    dist = decoded(fake_zenoh, "disturbances")[0]
    assert any(dist[k] != 0.0 for k in ("wind_x", "wind_y", "wind_z"))   # the paper's wind is on


def test_the_status_flags_and_the_disturbances_are_the_worlds(fake_zenoh):
    world, _, topics = make(fake_zenoh)
    world.advance([0.0] * 4, 2 * 500)        # rotors stopped 2 m up: it falls and crashes
    assert world.crashed and world.on_ground
    topics.publish(500)
    topics.set.flush()
    st = decoded(fake_zenoh, "plant_status")[-1]
    assert st["crashed"] == 1 and st["on_ground"] == 1
    arr, t = world.kernel_arrays(), 500 * 0.002
    wind, torque = np.empty(3), np.empty(3)
    wind_force(arr["wind"], t, wind)
    disturbance_torque(arr["torque"], t, torque)
    dist = decoded(fake_zenoh, "disturbances")[-1]
    assert [dist[k] for k in ("wind_x", "wind_y", "wind_z")] == wind.tolist() and wind[0] != 0.0
    assert [dist[k] for k in ("dist_p", "dist_q", "dist_r")] == torque.tolist()


def test_rates_are_sim_params(fake_zenoh):
    _, params, topics = make(fake_zenoh)
    assert params.get("SIM_ZEN_BATCH") == 200.0                 # the default (docs/zenoh.md, "Cost")
    params.set("SIM_ZEN_BATCH", 0.0)                           # each sample as it is due
    assert topics.set.batch_us == 0
    for tick in range(50):
        topics.publish(tick)
    assert len(decoded(fake_zenoh, "ground_truth")) == 5      # 50 Hz default, 0.1 s
    assert params.get("SIM_ZEN_TRUTH") == 50.0
    params.set("SIM_ZEN_TRUTH", 500.0)
    params.set("SIM_ZEN_DIST", 0.0)
    for tick in range(50, 100):
        topics.publish(tick)
    assert len(decoded(fake_zenoh, "ground_truth")) == 5 + 50
    assert len(decoded(fake_zenoh, "disturbances")) == 5
    (_, payload), = fake_zenoh.query("ftsitl/2/plant/parameters")
    assert json.loads(payload)["SIM_ZEN_TRUTH"] == 500.0


def test_events_as_texts(fake_zenoh):
    _, _, topics = make(fake_zenoh)
    topics.publish(13)
    topics.log("injected: rotor(s) 2 effectiveness 0 at t = 0.026 s")
    topics.log("y" * 200, severity=2)
    dec = Decoder(LOG_MESSAGE.to_json(2))
    rows = [row for r in fake_zenoh.puts["ftsitl/2/plant/log_message"] for row in dec.decode_all(r)]
    assert rows[0] == {"timestamp_us": 13 * 2000, "severity": 6,
                       "text": "injected: rotor(s) 2 effectiveness 0 at t = 0.026 s"}
    assert rows[1]["severity"] == 2 and rows[1]["text"] == "y" * TEXT_BYTES
