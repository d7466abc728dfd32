"""autopilot.node.topics: the autopilot's zenoh topics, their schemas from the core's tel
declaration, their rates (ZEN_RATE_*), the values they carry (a fake session records them)."""
import json
import math

import numpy as np
import pytest

from autopilot.core import layout as L
from autopilot.node.topics import LOG_MESSAGE, SCHEMAS, TEXT_BYTES, TOPICS, AutopilotTopics
from autopilot.params import ParamStore
from autopilot.vehicle import Autopilot
from autopilot.wire import ned_state
from ftsitl.topics.schema import Decoder

MEAS = np.array([0.3, -0.2, 1.5, 0.1, 0.2, -0.3, 0.05, -0.04, 0.7, 0.01, -0.02, 0.03, 600, 610, 620, 630.0])
# what the vehicle flies on: MEAS with equal rotor speeds (MEAS's unequal ones, at rates that do not
# change, read to the FDD as a lost rotor within 7 ticks: the fault-tolerant law would fly)
FLOWN = np.r_[MEAS[:12], [615.0] * 4]


@pytest.fixture
def flying():
    ap = Autopilot(ParamStore())
    ap.start_airborne(0.3, -0.2, 1.5)
    for _ in range(50):
        ap.step(FLOWN.copy())
    return ap


def decoded(session, name, sysid=4):
    key = f"ftsitl/{sysid}/autopilot/{name}"
    dec = Decoder((SCHEMAS.get(name) or LOG_MESSAGE).to_json(sysid))
    return [row for payload in session.puts.get(key, []) for row in dec.decode_all(payload)]


def test_tel_topics_declare_the_tel_regions_fields():
    tel = {r.name: r for r in L.TELEMETRY}
    cols = L.telemetry_columns()
    for name, _, _, fields, regions in TOPICS:
        if regions is None:
            continue
        tel_fields = [f for f in fields if f.type == "double" and f.name not in ("s_o_0", "s_o_1", "s_z")]
        assert [f.name for f in tel_fields] == [c for r in regions for c in cols if c == r or
                                                c.startswith(r + "_") and c[len(r) + 1:].isdigit()]
        for f in tel_fields:
            region = tel[f.name.rsplit("_", 1)[0] if f.name not in tel else f.name]
            assert f.unit in [u.strip() for u in region.unit.split(",")]


def test_each_topic_carries_the_values_of_the_step(fake_zenoh, flying):
    t = AutopilotTopics(fake_zenoh, 4, flying, lambda: MEAS)
    t.publish(100_000)
    t.set.flush()   # a batch due at a step of samples goes out at the next step: now
    tel = flying.core.tel
    fdd = decoded(fake_zenoh, "failure_detector_status")[0]
    assert fdd["timestamp_us"] == 100_000
    assert fdd["loe_2"] == tel[L.T_LOE + 2] and fdd["res_1"] == tel[L.T_RES + 1]
    assert fdd["lost"] == tel[L.T_LOST]
    fdd_state = ("fdd_stat", "fdd_judge", "fdd_mode", "fdd_cand", "fdd_lam", "fdd_lamc", "fdd_nsw", "fdd_nrev",
                 "fdd_nconf")
    for k, name in enumerate(fdd_state):   # distinct values: each field is its own region
        tel[L.OFFSETS["T_" + name.upper()]] = 0.5 + k
    t.publish(200_000)
    t.set.flush()
    fdd = decoded(fake_zenoh, "failure_detector_status")[-1]
    assert [fdd[name] for name in fdd_state] == [0.5 + k for k in range(len(fdd_state))]
    est = decoded(fake_zenoh, "disturbance_estimates")[0]
    assert [est[f"fnde_{i}"] for i in range(3)] == tel[L.T_FNDE:L.T_FNDE + 3].tolist()
    sp = decoded(fake_zenoh, "vehicle_local_position_setpoint")[0]
    assert [sp[f"ref_{i}"] for i in range(9)] == tel[L.T_REF:L.T_REF_END].tolist()
    law = decoded(fake_zenoh, "controller_status")[0]
    assert law["active_law"] == 0 and law["uf"] == tel[L.T_UF] and law["uf"] > 0
    outer = flying.core.scratch[L.W_OUTER:L.W_OUTER_END]
    assert [law["s_o_0"], law["s_o_1"], law["s_z"]] == outer[6:9].tolist()
    assert law["s_z"] != 0.0   # 1.5 m measured against a 1.5 m reference moving: not exactly on the surface
    odo = decoded(fake_zenoh, "vehicle_odometry")[0]
    s = ned_state(MEAS)
    assert [odo[k] for k in ("x", "y", "z")] == pytest.approx(s["pos"], rel=1e-6)
    assert odo["z"] < 0   # NED: 1.5 m up is z = -1.5
    assert [odo[k] for k in ("roll", "pitch", "yaw")] == pytest.approx(s["att"], rel=1e-6)
    mot = decoded(fake_zenoh, "actuator_motors")[0]
    assert [mot[f"w_cmd_{i}"] for i in range(4)] == pytest.approx(flying.core.w_cmd.tolist(), rel=1e-6)
    assert mot["w_meas_3"] == 630.0
    assert decoded(fake_zenoh, "vehicle_angular_velocity")[0]["xyz_1"] == pytest.approx(0.02)



def test_the_measurement_topics_take_each_steps_measurement(fake_zenoh, flying):
    """vehicle_odometry, vehicle_angular_velocity and actuator_motors share one conversion a
    step: each sample carries its own step's measurement and commands, also at other rates."""
    meas = MEAS.copy()
    flying.params.set("ZEN_RATE_ANGVEL", 25.0, save=False)   # every other sample of the odometry's
    t = AutopilotTopics(fake_zenoh, 4, flying, lambda: meas)
    for k in range(5):   # 50 Hz: a step in ten
        meas[:] = MEAS + k
        flying.core.w_cmd[:] = 500.0 + k
        t.publish(k * 20_000)
    t.set.flush()
    odo = decoded(fake_zenoh, "vehicle_odometry")
    assert [r["x"] for r in odo] == pytest.approx([MEAS[0] + k for k in range(5)], rel=1e-6)
    assert [r["z"] for r in odo] == pytest.approx([-(MEAS[2] + k) for k in range(5)], rel=1e-6)   # NED
    mot = decoded(fake_zenoh, "actuator_motors")
    assert [(r["w_cmd_0"], r["w_meas_3"]) for r in mot] == [(500.0 + k, 630.0 + k) for k in range(5)]
    rates = decoded(fake_zenoh, "vehicle_angular_velocity")
    assert [r["timestamp_us"] for r in rates] == [0, 40_000, 80_000]
    assert [r["xyz_1"] for r in rates] == pytest.approx([-(MEAS[10] + k) for k in (0, 2, 4)], rel=1e-6)

def test_after_a_reboot_the_topics_read_the_new_core(fake_zenoh, flying):
    """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN makes a new control core (Autopilot.reboot): the topics
    then carry its values (its FDD cleared, its commands), not those the old one had last."""
    t = AutopilotTopics(fake_zenoh, 4, flying, lambda: FLOWN)
    old = flying.core
    old.tel[L.T_LOST] = 3.0                   # the old core's FDD had latched rotor 3
    old.tel[L.T_FNDE:L.T_FNDE + 3] = 7.0
    old.w_cmd[:] = 600.0
    flying.core.arm(False)
    flying.reboot()
    assert flying.core is not old
    for _ in range(3):
        flying.step(FLOWN.copy())
    new = flying.core
    t.publish(100_000)
    t.set.flush()
    fdd = decoded(fake_zenoh, "failure_detector_status")[-1]
    assert fdd["lost"] == new.tel[L.T_LOST] != 3.0
    est = decoded(fake_zenoh, "disturbance_estimates")[-1]
    assert [est[f"fnde_{i}"] for i in range(3)] == new.tel[L.T_FNDE:L.T_FNDE + 3].tolist()
    mot = decoded(fake_zenoh, "actuator_motors")[-1]
    assert [mot[f"w_cmd_{i}"] for i in range(4)] == new.w_cmd.tolist() != [600.0] * 4
    law = decoded(fake_zenoh, "controller_status")[-1]
    assert law["uf"] == new.tel[L.T_UF] or (math.isnan(law["uf"]) and math.isnan(new.tel[L.T_UF]))


def test_rates_follow_the_parameters(fake_zenoh, flying):
    assert flying.params.get("ZEN_BATCH_MS") == 200.0            # the default (docs/zenoh.md, "Cost")
    flying.params.set("ZEN_BATCH_MS", 100.0, save=False)
    t = AutopilotTopics(fake_zenoh, 4, flying, lambda: MEAS)
    assert t.set.batch_us == 100_000
    for k in range(50):
        t.publish(k * 2000)
    assert len(decoded(fake_zenoh, "vehicle_odometry")) == 1   # the first at the next step, the next 4
    t.publish(50 * 2000)                                        # wait for the batch after 100 ms, due
    assert len(decoded(fake_zenoh, "vehicle_odometry")) == 1   # at a step of samples: it goes out
    t.publish(51 * 2000)                                        # at the next step
    times = [d["timestamp_us"] for d in decoded(fake_zenoh, "vehicle_odometry")]
    assert times == [0, 20_000, 40_000, 60_000, 80_000, 100_000]   # 50 Hz, each its own time
    odometry = fake_zenoh.puts["ftsitl/4/autopilot/vehicle_odometry"]
    assert [len(p) / SCHEMAS["vehicle_odometry"].size for p in odometry] == [1, 5]   # one payload a batch
    flying.params.set("ZEN_BATCH_MS", 0.0, save=False)          # no batching: each as it is due
    t.refresh_params()
    assert t.set.batch_us == 0
    t.publish(51 * 2000)
    assert len(decoded(fake_zenoh, "vehicle_odometry")) == 6
    t.publish(60 * 2000)
    assert len(decoded(fake_zenoh, "vehicle_odometry")) == 7
    assert [len(p) / SCHEMAS["vehicle_odometry"].size for p in odometry] == [1, 5, 1]   # one sample a put
    fake_zenoh.puts.clear()
    t.restart(0)
    for k in range(50):
        t.publish(k * 2000)
    assert len(decoded(fake_zenoh, "vehicle_odometry")) == 5   # 50 Hz default over 0.1 s
    flying.params.set("ZEN_RATE_FDD", 0.0, save=False)
    flying.params.set("ZEN_RATE_ODOM", 500.0, save=False)
    t.refresh_params()
    before = len(decoded(fake_zenoh, "failure_detector_status"))
    for k in range(50, 100):
        t.publish(k * 2000)
    assert len(decoded(fake_zenoh, "failure_detector_status")) == before
    assert len(decoded(fake_zenoh, "vehicle_odometry")) == 5 + 50
    t.restart(0)   # the simulator restarted: due again from its new time
    t.publish(0)
    assert decoded(fake_zenoh, "vehicle_odometry")[-1]["timestamp_us"] == 0


def test_texts_schemas_and_parameters(fake_zenoh, flying):
    t = AutopilotTopics(fake_zenoh, 4, flying, lambda: MEAS)
    t.publish(40_000)
    t.log(2, "Rotor 3 lost")
    t.log(6, "x" * 300)
    logs = decoded(fake_zenoh, "log_message")
    assert logs[0] == {"timestamp_us": 40_000, "severity": 2, "text": "Rotor 3 lost"}
    assert logs[1]["text"] == "x" * TEXT_BYTES
    (key, payload), = fake_zenoh.query("ftsitl/4/autopilot/vehicle_odometry/schema")
    assert key == "ftsitl/4/autopilot/vehicle_odometry/schema"
    field = json.loads(payload)["fields"][1]
    assert field == {"name": "x", "type": "float", "unit": "m", "description": "north"}
    (_, payload), = fake_zenoh.query("ftsitl/4/autopilot/parameters")
    params = json.loads(payload)
    assert params["CTL_EST"] == 2 and isinstance(params["CTL_EST"], int) and params["ZEN_RATE_LAW"] == 50.0
    t.close()
    assert fake_zenoh.closed


def test_a_failing_document_never_reaches_the_loop(fake_zenoh, flying):
    t = AutopilotTopics(fake_zenoh, 4, flying, lambda: MEAS)
    flying.params = None   # the parameters document now raises
    assert fake_zenoh.query("ftsitl/4/autopilot/parameters") == []
    assert t.set.stats["zenoh_query_errors"] == 1


def test_surfaces_are_nan_while_the_outer_loop_does_not_run(fake_zenoh):
    ap = Autopilot(ParamStore())   # on the ground, disarmed
    ap.step(MEAS.copy())
    topics = AutopilotTopics(fake_zenoh, 4, ap, lambda: MEAS)
    topics.publish(100_000)
    topics.set.flush()
    law = decoded(fake_zenoh, "controller_status")[0]
    assert all(np.isnan(law[k]) for k in ("s_o_0", "s_o_1", "s_z"))
