"""The plant's MAVLink boundary: paper frame -> NED/FRD wire values, the sensor datagram,
rotor commands back; timed events and SIM_* parameters."""
import math
import os

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from sitl_plant import wire  # noqa: E402
from sitl_plant.airframe import default_airframe  # noqa: E402
from sitl_plant.events import EventError, apply_event, event_tick, event_to_json, parse_events  # noqa: E402
from sitl_plant.sim_params import SimParams  # noqa: E402
from sitl_plant.world import World  # noqa: E402

NAN = float("nan")


def random_meas(rng):
    m = rng.uniform(-1, 1, 16) * np.r_[[30] * 3, [4] * 3, 3.1, 1.5, 3.1, [6] * 3, [1] * 4]
    m[12:] = rng.uniform(0, 400, 4)
    return m


def paper_rotation(phi, theta, psi):
    """Body -> world of the paper (z up): R = Rz(psi) Ry(theta) Rx(phi)."""
    return Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()


def test_frames_map_to_ned_frd():
    m = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 0.01, 0.02, 0.03, 100, 200, 300, 0.0])
    w = wire.encode_sensors(m)
    assert w.dtype == np.float32 and w.shape == (wire.N_WIRE_SENSORS,)
    np.testing.assert_array_equal(w[0:3], np.float32([1.0, -2.0, -3.0]))
    np.testing.assert_array_equal(w[3:7], np.float32([1, 0, 0, 0]))
    np.testing.assert_array_equal(w[7:10], np.float32([0.1, -0.2, -0.3]))
    np.testing.assert_array_equal(w[10:13], np.float32([0.01, -0.02, -0.03]))
    np.testing.assert_allclose(w[13:17], np.array([100, 200, 300, 0]) * 60 / (2 * math.pi), rtol=1e-7)


def test_quaternion_is_the_ned_attitude():
    rng = np.random.default_rng(3)
    T = np.diag([1.0, -1.0, -1.0])   # paper <-> NED and body <-> FRD
    for _ in range(200):
        m = random_meas(rng)
        q = wire.encode_sensors(m)[3:7].astype(np.float64)
        r_ned = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()   # FRD -> NED
        expect = T @ paper_rotation(m[6], m[7], m[8]) @ T
        np.testing.assert_allclose(r_ned, expect, atol=2e-6)


def test_sensor_datagram_is_pymavlink_bytes_and_decodes_to_the_wire_values():
    rng = np.random.default_rng(5)
    buf = np.zeros(wire.SENSOR_DATAGRAM_MAX, np.uint8)
    parser = mavlink2.MAVLink(None)
    for k, seq in enumerate([0, 17, 251, 255]):
        w = wire.encode_sensors(random_meas(rng))
        if k == 3:
            w[13] = 0.0   # a stopped rotor: RAW_RPM payload truncated to one byte
        n = wire.pack_sensor_datagram(w, 2000 * k + 123, seq, 3, 25, buf)
        mav = mavlink2.MAVLink(None, srcSystem=3, srcComponent=25)
        mav.seq = seq
        cov = [NAN] + [0.0] * 20
        f = [float(v) for v in w]
        ref = mav.odometry_encode(2000 * k + 123, 1, 1, f[0], f[1], f[2], f[3:7], f[7], f[8], f[9], f[10],
                                  f[11], f[12], cov, cov, 0, 0, 0).pack(mav)
        for i in range(4):
            mav.seq = (seq + 1 + i) & 0xFF
            ref += mavlink2.MAVLink_raw_rpm_message(i, f[13 + i]).pack(mav)
        assert bytes(buf[:n]) == ref
        msgs = parser.parse_buffer(bytes(buf[:n]))
        assert [m.get_type() for m in msgs] == ["ODOMETRY"] + ["RAW_RPM"] * 4
        o = msgs[0]
        got = np.float32([o.x, o.y, o.z, *o.q, o.vx, o.vy, o.vz, o.rollspeed, o.pitchspeed, o.yawspeed]
                         + [r.frequency for r in msgs[1:]])
        np.testing.assert_array_equal(got, w)
        assert (o.frame_id, o.child_frame_id, o.time_usec) == (1, 1, 2000 * k + 123)
        assert math.isnan(o.pose_covariance[0]) and math.isnan(o.velocity_covariance[0])
        assert [r.index for r in msgs[1:]] == [0, 1, 2, 3]
        assert n <= wire.SENSOR_DATAGRAM_MAX


def test_the_actuator_datagram_reader_reads_what_pymavlink_reads_and_refuses_the_rest():
    rng = np.random.default_rng(11)
    parser = mavlink2.MAVLink(None)
    controls, mode_flags = np.empty(4, np.float32), np.empty(2, np.int64)
    hil = mavlink2.MAVLink_hil_actuator_controls_message
    assert (wire.MSG_ID_HIL_ACTUATOR_CONTROLS, wire.CRC_EXTRA_HIL_ACTUATOR_CONTROLS) == \
        (hil.id, hil.crc_extra)
    for k in range(200):
        mav = mavlink2.MAVLink(None, srcSystem=3, srcComponent=int(rng.integers(0, 256)))
        mav.seq = int(rng.integers(0, 256))
        c = [float(v) for v in np.float32(rng.uniform(-0.2, 1.2, 4))]
        if k % 20 == 0:
            c = [0.0] * 4                                        # trailing zeros truncated
        mode, flags = [0, 128, 129][k % 3], [0, 1][k % 2]
        data = mav.hil_actuator_controls_encode(2000 * k + 7, c + [0.0] * 12, mode, flags).pack(mav)
        m = parser.parse_buffer(data)[0]
        t = wire.unpack_actuator_datagram(np.frombuffer(data, np.uint8), 3, controls, mode_flags)
        assert t == m.time_usec == 2000 * k + 7
        assert controls.tolist() == m.controls[:4] and mode_flags.tolist() == [m.mode, m.flags]
    good = np.frombuffer(data, np.uint8)
    controls[:] = 5.0
    mode_flags[:] = 5
    flipped = good.copy()
    flipped[20] ^= 1                                             # a checksum that fails
    signed = good.copy()
    signed[2] = 1                                                # MAVLINK_IFLAG_SIGNED: pymavlink's job
    other = np.frombuffer(mavlink2.MAVLink(None, srcSystem=3).heartbeat_encode(2, 12, 0, 0, 4).pack(
        mavlink2.MAVLink(None, srcSystem=3)), np.uint8)
    for bad in (good[:-1], good[:12], np.zeros(0, np.uint8), np.concatenate([good, good]), flipped, signed,
                other):
        assert wire.unpack_actuator_datagram(bad, 3, controls, mode_flags) == -1
    assert wire.unpack_actuator_datagram(good, 4, controls, mode_flags) == -1   # another sysid
    assert (controls == 5.0).all() and (mode_flags == 5).all()  # untouched when refused


def test_decode_actuators_scales_and_clips():
    c = np.float32([0.0, 0.5, 1.0, 0.25])
    np.testing.assert_array_equal(wire.decode_actuators(c, 400.0), [0.0, 200.0, 400.0, 100.0])
    np.testing.assert_array_equal(wire.decode_actuators(np.float32([-1, 2, NAN, np.inf]), 400.0),
                                  [0.0, 400.0, 0.0, 400.0])
    c = np.float32([0.3, 0.7, 0.123456, 0.999])
    assert wire.decode_actuators(c, 400.0)[2] == float(np.float32(0.123456)) * 400.0


def test_force_frames():
    assert wire.force_ned_to_paper(1.0, 2.0, 3.0) == (1.0, -2.0, -3.0)
    assert wire.force_paper_to_ned(*wire.force_ned_to_paper(0.5, -0.25, 2.0)) == (0.5, -0.25, 2.0)


# ------------------------------------------------------------------ events
def test_events_parse_defaults_and_refusals():
    evs = parse_events([{"t": 2.0, "kind": "restore", "rotor": 1},
                        {"t": 1.0, "kind": "fail", "rotor": 1},
                        {"kind": "wind", "form": "paper", "t_on": 40.0, "t_off": None},
                        {"t": 8.0, "kind": "torque"}])
    assert [e.kind for e in evs] == ["wind", "fail", "restore", "torque"]
    assert evs[1].effectiveness == 0.0 and evs[2].effectiveness == 1.0
    assert math.isinf(evs[0].t_off) and evs[3].t_on == 8.0 and evs[3].amplitude == 0.01
    for bad in ([{"t": 1, "kind": "fail", "rotor": 5}], [{"t": -1, "kind": "fail", "rotor": 1}],
                [{"kind": "blow"}], [{"kind": "fail", "rotor": 1, "wat": 1}],
                [{"kind": "wind", "form": "gale"}], [{"kind": "wind", "t_on": 5, "t_off": 4}],
                [{"kind": "fail", "rotor": 1, "effectiveness": 1.5}], {"kind": "fail"}):
        with pytest.raises(EventError):
            parse_events(bad)


def test_event_json_round_trip_and_tick_rule():
    evs = parse_events([{"t": 0.3, "kind": "wind", "form": "constant", "force": [0.1, 0.2, 0.0],
                         "turbulence": 0.05, "turbulence_tau": 2.0},
                        {"t": 1.0, "kind": "fail", "rotor": 3, "effectiveness": 0.5}])
    assert parse_events([event_to_json(e) for e in evs]) == evs
    assert event_tick(0.0) == 0 and event_tick(0.002) == 1 and event_tick(0.0021) == 2
    assert event_tick(8.0) == 4000 and event_tick(0.3) == 150


def test_apply_event_changes_the_world():
    w = World(default_airframe(), seed=0)
    fail, restore, wind, torque = parse_events([
        {"t": 0, "kind": "fail", "rotor": 2, "effectiveness": 0.25},
        {"t": 1, "kind": "restore", "rotor": 2},
        {"t": 2, "kind": "wind", "form": "constant", "force": [0.3, 0.0, 0.0], "turbulence": 0.1},
        {"t": 3, "kind": "torque", "form": "sine", "amplitude": 0.02, "t_on": 3.0}])
    apply_event(w, fail)
    assert w.rotor_effectiveness[1] == 0.25
    apply_event(w, restore)
    assert w.rotor_effectiveness[1] == 1.0
    apply_event(w, wind)
    assert w.wind_params[2] == 0.3 and w.wind_params[7] == 0.1
    apply_event(w, torque)
    assert w.torque_params[5] == 0.02


# ------------------------------------------------------------------ SIM_* parameters
class _Node:
    tick = 7
    speed = 0.0
    hold_tick = -1
    state_rate = 0.0

    def set_speed(self, v):
        self.speed = v

    def set_hold_tick(self, v):
        self.hold_tick = int(v)


def test_sim_params_are_views_of_the_world():
    w = World(default_airframe(), seed=0)
    node = _Node()
    p = SimParams(w, node)
    assert p.set("SIM_WIND_FORM", 1) == 1
    assert p.set("SIM_WIND_FY", 0.5) == 0.5        # east
    assert w.wind_params[3] == -0.5                # paper y = -east
    p.set("SIM_WIND_FZ", 0.2)
    assert w.wind_params[4] == -0.2 and p.get("SIM_WIND_FZ") == 0.2
    p.set("SIM_WIND_T_OFF", -1)
    assert math.isinf(w.wind_params[6]) and p.get("SIM_WIND_T_OFF") == -1
    p.set("SIM_WIND_TURB", 0.3)
    assert list(w.wind_params[7:10]) == [0.3] * 3
    p.set("SIM_DIST_TQ", 0.01)
    assert w.torque_params[5] == 0.01
    p.set("SIM_ROT3_EFF", 0.0)
    assert w.rotor_effectiveness[2] == 0.0
    p.set("SIM_ENGINE_MUL", 0.4)
    p.set("SIM_ENGINE_FAIL", 1)
    assert list(w.rotor_effectiveness) == [0.4, 1.0, 1.0, 1.0]
    p.set("SIM_ENGINE_FAIL", 0)
    assert list(w.rotor_effectiveness) == [1.0] * 4
    p.set("SIM_HOLD_TICK", 1000)
    assert node.hold_tick == 1000
    assert p.get("SIM_TICK") == 7
    with pytest.raises(ValueError):
        p.set("SIM_TICK", 3)
    with pytest.raises(ValueError):
        p.set("SIM_WIND_FORM", 1.5)
    with pytest.raises(ValueError):
        p.set("SIM_ROT1_EFF", 2.0)
    with pytest.raises(ValueError):
        p.set("SIM_WIND_FX", NAN)
    with pytest.raises(KeyError):
        p.set("SIM_NOPE", 1)
    assert all(len(n) <= 16 for n in p.names())
