"""The autopilot's MAVLink boundary: wire values -> paper-frame measurement, rotor
commands -> HIL_ACTUATOR_CONTROLS controls, and the other frame conversions."""
import math
import os

import numpy as np
from scipy.spatial.transform import Rotation

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot import wire  # noqa: E402

NAN = float("nan")


def ned_wire(meas):
    """An independent paper -> wire encoder (scipy), float32."""
    T = np.diag([1.0, -1.0, -1.0])
    r = T @ Rotation.from_euler("ZYX", [meas[8], meas[7], meas[6]]).as_matrix() @ T
    x, y, z, w = Rotation.from_matrix(r).as_quat()
    out = np.r_[meas[0], -meas[1], -meas[2], w, x, y, z, meas[3], -meas[4], -meas[5],
                meas[9], -meas[10], -meas[11], meas[12:16] * 60 / (2 * math.pi)]
    return out.astype(np.float32)


def test_identity_attitude_and_signs():
    w = np.float32([1, 2, 3, 1, 0, 0, 0, 0.1, 0.2, 0.3, 0.01, 0.02, 0.03, 600, 1200, 0, 60])
    m = wire.decode_sensors(w)
    assert m.dtype == np.float64 and m.shape == (16,)
    np.testing.assert_array_equal(m[0:3], [1.0, -2.0, -3.0])
    np.testing.assert_array_equal(m[6:9], [0.0, -0.0, -0.0])
    np.testing.assert_allclose(m[3:6], [0.1, -0.2, -0.3], rtol=1e-7)
    np.testing.assert_allclose(m[9:12], [0.01, -0.02, -0.03], rtol=1e-7)
    np.testing.assert_allclose(m[12:16], np.array([600, 1200, 0, 60]) * 2 * math.pi / 60)


def test_round_trip_through_an_independent_encoder():
    rng = np.random.default_rng(11)
    for _ in range(300):
        m = rng.uniform(-1, 1, 16) * np.r_[[30] * 3, [4] * 3, 3.0, 1.4, 3.0, [6] * 3, [1] * 4]
        m[12:] = rng.uniform(0, 400, 4)
        d = wire.decode_sensors(ned_wire(m))
        np.testing.assert_allclose(d, m, rtol=2e-6, atol=2e-5)


def test_quaternion_is_normalised_and_pitch_clamped():
    w = np.zeros(17, np.float32)
    w[3:7] = [2.0, 0.0, 0.0, 0.0]          # not unit: same attitude
    np.testing.assert_array_equal(wire.decode_sensors(w)[6:9], [0.0, -0.0, -0.0])
    w[3:7] = [math.sqrt(0.5), 0.0, math.sqrt(0.5) * 1.000001, 0.0]
    assert np.isfinite(wire.decode_sensors(w)).all()


def test_encode_actuators_normalises_and_clips():
    c = wire.encode_actuators([0.0, 200.0, 400.0, 800.0], 400.0)
    assert c.dtype == np.float32
    np.testing.assert_array_equal(c, [0.0, 0.5, 1.0, 1.0])
    np.testing.assert_array_equal(wire.encode_actuators([-5.0, NAN, 100.0, 1e9], 400.0), [0, 0, 0.25, 1])


def _msgs(frame=1, indices=(0, 1, 2, 3)):
    mav = mavlink2.MAVLink(None, 1, 25)
    cov = [NAN] + [0.0] * 20
    o = mav.odometry_encode(0, frame, 1, 1.0, 2.0, 3.0, [1, 0, 0, 0], 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, cov, cov)
    return o, [mavlink2.MAVLink_raw_rpm_message(i, 100.0 * (i + 1)) for i in indices]


def test_sensors_from_messages():
    o, rpms = _msgs(indices=(3, 1, 0, 2))
    w = wire.sensors_from_messages(o, rpms)
    # rotor i's frequency lands at 13 + index whatever the frame order
    np.testing.assert_array_equal(w, np.float32([1, 2, 3, 1, 0, 0, 0, 4, 5, 6, 7, 8, 9, 100, 200, 300, 400]))
    assert wire.sensors_from_messages(*_msgs(frame=8)) is None          # not LOCAL_NED
    assert wire.sensors_from_messages(*_msgs(indices=(0, 1, 1, 2))) is None
    assert wire.sensors_from_messages(*_msgs(indices=(0, 1, 2, 7))) is None
    assert wire.sensors_from_messages(*_msgs(indices=(0, 1, 2))) is None


def test_global_and_mission_positions():
    lat, lon, alt = wire.local_to_global(10.0, -20.0, 5.0)
    np.testing.assert_allclose(wire.global_to_local(lat, lon, 5.0), (10.0, -20.0, 5.0), atol=1e-6)
    assert lat > wire.HOME_LAT_DEG and lon > wire.HOME_LON_DEG and alt == wire.HOME_ALT_M + 5.0
    x, y, z = wire.mission_position(1, 5.0, 0.0, -2.5)
    assert (x, y, z) == (5.0, 0.0, 2.5) and math.copysign(1, y) == 1.0   # no -0.0
    x, y, z = wire.mission_position(0, lat, lon, wire.HOME_ALT_M + 3.0)
    np.testing.assert_allclose((x, y, z), (10.0, -20.0, 3.0), atol=1e-6)
    assert wire.mission_position(6, NAN, NAN, 4.0)[2] == 4.0
    assert all(math.isnan(v) for v in wire.mission_position(2, 1.0, 2.0, 3.0))
    assert wire.ned_state(np.arange(16.0))["att"] == (6.0, -7.0, -8.0)
    meas = np.random.default_rng(3).normal(size=16)
    ned = wire.ned_state(meas)
    assert (meas[:12] * wire.NED_SIGNS).tolist() == [*ned["pos"], *ned["vel"], *ned["att"], *ned["rates"]]


def test_the_sensor_datagram_unpacker_reads_what_pymavlink_reads_and_refuses_the_rest():
    from ftsitl.mavlink.datagram import new_parser, parse_datagram
    from sitl_plant.wire import SENSOR_DATAGRAM_MAX, encode_sensors, pack_sensor_datagram

    rng = np.random.default_rng(7)
    parser, stats = new_parser(), {k: 0 for k in ("bad_datagrams", "truncated", "bad_frames")}
    out, ref = np.empty(17, np.float32), np.empty(17, np.float32)
    buf = np.empty(SENSOR_DATAGRAM_MAX, np.uint8)
    for tick in range(300):
        meas = rng.normal(size=16) * 3
        if tick % 50 == 0:
            meas[:] = 0.0                                       # trailing zeros truncated
        n = pack_sensor_datagram(encode_sensors(meas), tick * 2000, tick & 0xFF, 3, 25, buf)
        data = bytes(buf[:n])
        msgs = parse_datagram(parser, data, stats)
        assert wire.sensors_from_messages(msgs[0], msgs[1:5], ref) is not None
        assert wire.unpack_sensor_datagram(np.frombuffer(data, np.uint8), 3, 25, out) == tick * 2000
        assert out.tobytes() == ref.tobytes()
    good = np.frombuffer(data, np.uint8)
    out[:] = 5.0
    for bad in (good[:-1], good[:100], np.concatenate([good, good[-17:]])):
        assert wire.unpack_sensor_datagram(bad, 3, 25, out) == -1
    flipped = good.copy()
    flipped[40] ^= 1                                            # a checksum that fails
    assert wire.unpack_sensor_datagram(flipped, 3, 25, out) == -1
    signed = good.copy()
    signed[2] = 1                                               # MAVLINK_IFLAG_SIGNED: pymavlink's job
    assert wire.unpack_sensor_datagram(signed, 3, 25, out) == -1
    assert wire.unpack_sensor_datagram(good, 4, 25, out) == -1                 # another sysid
    assert wire.unpack_sensor_datagram(good, 3, 1, out) == -1                  # another component
    assert (out == 5.0).all()                                   # untouched when refused
    odom, rpm = mavlink2.MAVLink_odometry_message, mavlink2.MAVLink_raw_rpm_message
    assert (wire._MSG_ID_ODOMETRY, wire._CRC_EXTRA_ODOMETRY) == (odom.id, odom.crc_extra)
    assert (wire._MSG_ID_RAW_RPM, wire._CRC_EXTRA_RAW_RPM) == (rpm.id, rpm.crc_extra)


def test_the_actuator_datagram_is_pymavlinks_bytes():
    rng = np.random.default_rng(13)
    buf = np.empty(wire.ACTUATOR_DATAGRAM_MAX, np.uint8)
    hil = mavlink2.MAVLink_hil_actuator_controls_message
    assert (wire._MSG_ID_HIL_ACTUATOR_CONTROLS, wire._CRC_EXTRA_HIL_ACTUATOR_CONTROLS) == \
        (hil.id, hil.crc_extra)
    for k, seq in enumerate([0, 1, 200, 255] * 25):
        w = rng.uniform(-50.0, 450.0, 4)
        if k % 10 == 0:
            w[:] = 0.0                                          # trailing zeros truncated
        controls = wire.encode_actuators(w, 400.0)
        mode, flags = [0, 128][k % 2], [0, 1][(k // 2) % 2]
        n = wire.pack_actuator_datagram(controls, 2000 * k + 3, flags, mode, seq, 7, 1, buf)
        mav = mavlink2.MAVLink(None, srcSystem=7, srcComponent=1)
        mav.seq = seq
        ref = mav.hil_actuator_controls_encode(2000 * k + 3, controls.tolist() + [0.0] * 12, mode,
                                               flags).pack(mav)
        assert bytes(buf[:n]) == ref
