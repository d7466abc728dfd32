"""The autopilot's side of the MAVLink boundary: the ONLY place where the autopilot converts
between its paper frame (z up, body z along thrust) and MAVLink's NED / FRD.

Frame mapping (both directions): N = x, E = -y, D = -z; body FRD = (x_b, -y_b, -z_b).
So roll_ned = phi, pitch_ned = -theta, yaw_ned = -psi; rates FRD = (p, -q, -r);
velocities NED = (vx, -vy, -vz).

Sensor wire vector (float32, length :data:`N_WIRE_SENSORS`): exactly the MAVLink field
values of one sensor datagram from the simulator (ODOMETRY + 4 x RAW_RPM)::

    index  field                                   message
    0-2    x, y, z            (m, NED)             ODOMETRY  frame_id = MAV_FRAME_LOCAL_NED
    3-6    q = w, x, y, z     (FRD -> NED)         ODOMETRY
    7-9    vx, vy, vz         (m/s, NED)           ODOMETRY  child_frame_id = MAV_FRAME_LOCAL_NED
    10-12  rollspeed, pitchspeed, yawspeed (rad/s, body FRD)   ODOMETRY
    13-16  frequency of rotor 1..4 (rpm)           RAW_RPM, index 0..3

:func:`unpack_sensor_datagram` reads a sensor datagram as the plant packs it (five unsigned
MAVLink 2 frames, checksums checked) in a few us instead of pymavlink's 100 us; anything else
(signed, other frames, a bad checksum) it leaves to pymavlink (``sensors_from_messages``).

Actuator wire vector (float32, 4): HIL_ACTUATOR_CONTROLS ``controls[0..3]`` = rotor speed
command / MDL_W_MAX, clipped to [0, 1]; the other 12 controls are 0.
:func:`pack_actuator_datagram` writes that answer (one unsigned MAVLink 2 frame) itself, byte
for byte what pymavlink's ``pack`` gives, in about 1 us instead of 12 (70 in the paced loop).

The in-process transport calls the same functions as the UDP node (the plant's
``encode_sensors`` then :func:`decode_sensors`; :func:`encode_actuators` then the plant's
``decode_actuators``), so both give bit-identical trajectories.

Also here, because they are frame conversions too: telemetry (paper state -> NED, local ->
global with a fixed home) and ground-station targets (NED / global -> paper).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ftsitl.x25 import frame_v2, read_frame_v2

N_WIRE_SENSORS = 17
(WS_X, WS_Y, WS_Z, WS_QW, WS_QX, WS_QY, WS_QZ, WS_VX, WS_VY, WS_VZ,
 WS_ROLLSPEED, WS_PITCHSPEED, WS_YAWSPEED, WS_RPM1, WS_RPM2, WS_RPM3, WS_RPM4) = range(17)
N_WIRE_ACTUATORS = 4
N_MEAS = 16

RPM_TO_RAD_S = 2.0 * math.pi / 60.0

#: Home of the local frame for global coordinates (PX4 SITL's default location, Zurich).
HOME_LAT_DEG = 47.397742
HOME_LON_DEG = 8.545594
HOME_ALT_M = 488.0
EARTH_RADIUS_M = 6371000.0


# --------------------------------------------------------------------------- sensors
@njit(cache=True)
def decode_sensors_into(wire, out):
    """Sensor wire vector (float32, 17) -> paper-frame measurement (16) in place."""
    qw = float(wire[WS_QW]); qx = float(wire[WS_QX]); qy = float(wire[WS_QY]); qz = float(wire[WS_QZ])
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if n > 0.0:
        qw /= n; qx /= n; qy /= n; qz /= n
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = 2.0 * (qw * qy - qz * qx)
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    pitch = math.asin(s)
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    out[0] = wire[WS_X]
    out[1] = -float(wire[WS_Y])
    out[2] = -float(wire[WS_Z])
    out[3] = wire[WS_VX]
    out[4] = -float(wire[WS_VY])
    out[5] = -float(wire[WS_VZ])
    out[6] = roll
    out[7] = -pitch
    out[8] = -yaw
    out[9] = wire[WS_ROLLSPEED]
    out[10] = -float(wire[WS_PITCHSPEED])
    out[11] = -float(wire[WS_YAWSPEED])
    for i in range(4):
        out[12 + i] = float(wire[WS_RPM1 + i]) * RPM_TO_RAD_S


def decode_sensors(wire_f32) -> np.ndarray:
    """Sensor wire vector (float32, 17) -> new paper-frame measurement (16, float64):
    [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r, w1..w4 (rad/s)]."""
    out = np.empty(N_MEAS)
    decode_sensors_into(np.asarray(wire_f32, dtype=np.float32), out)
    return out


_MSG_ID_ODOMETRY = 331          # common.xml; checked against pymavlink in the tests
_CRC_EXTRA_ODOMETRY = 91
_ODOMETRY_LEN = 233             # u64 time_usec, 55 floats, 5 bytes (frame ids, extensions)
_MSG_ID_RAW_RPM = 339
_CRC_EXTRA_RAW_RPM = 199
_RAW_RPM_LEN = 5                # float frequency, u8 index


@njit(cache=True)
def unpack_sensor_datagram(buf, sysid, compid, out):
    """One sensor datagram (uint8 array) -> its ODOMETRY's time_usec, the wire vector in
    ``out`` (float32, 17); -1 (``out`` untouched) unless ``buf`` is exactly ODOMETRY then four
    RAW_RPM (indices 0..3, each once), unsigned MAVLink 2 frames from (``sysid``, ``compid``)
    with good checksums and both ODOMETRY frame ids MAV_FRAME_LOCAL_NED (1). The same values
    as pymavlink then :func:`sensors_from_messages` (MAVLink 2 trailing zeros restored)."""
    n = buf.shape[0]
    wire = np.empty(17, dtype=np.float32)
    odom = np.empty(_ODOMETRY_LEN, dtype=np.uint8)
    rpm = np.empty(_RAW_RPM_LEN, dtype=np.uint8)
    time_usec = np.int64(-1)
    seen = 0
    pos = 0
    for k in range(5):
        if k == 0:
            end = read_frame_v2(buf, pos, n, _MSG_ID_ODOMETRY, _CRC_EXTRA_ODOMETRY, _ODOMETRY_LEN, odom)
        else:
            end = read_frame_v2(buf, pos, n, _MSG_ID_RAW_RPM, _CRC_EXTRA_RAW_RPM, _RAW_RPM_LEN, rpm)
        if end < 0 or buf[pos + 5] != sysid or buf[pos + 6] != compid:
            return -1
        if k == 0:
            if odom[228] != 1 or odom[229] != 1:
                return -1
            time_usec = odom[0:8].copy().view(np.int64)[0]
            wire[0:13] = odom[8:60].copy().view(np.float32)
        else:
            i = rpm[4]
            if i > 3 or seen & (1 << i):
                return -1
            seen |= 1 << i
            wire[WS_RPM1 + i] = rpm[0:4].copy().view(np.float32)[0]
        pos = end
    if pos != n or seen != 0b1111 or time_usec < 0:
        return -1
    out[:] = wire
    return time_usec


def sensors_from_messages(odom, rpms, out=None) -> np.ndarray | None:
    """Fill the sensor wire vector (float32, 17) from a decoded ODOMETRY and the four
    RAW_RPM messages (index 0..3, any order) of one datagram. Returns None if the set is
    not usable (frames other than LOCAL_NED, a missing or repeated rotor index)."""
    if odom.frame_id != 1 or odom.child_frame_id != 1:   # MAV_FRAME_LOCAL_NED
        return None
    if out is None:
        out = np.empty(N_WIRE_SENSORS, dtype=np.float32)
    q = odom.q
    out[0:13] = (odom.x, odom.y, odom.z, q[0], q[1], q[2], q[3], odom.vx, odom.vy, odom.vz,
                 odom.rollspeed, odom.pitchspeed, odom.yawspeed)
    seen = 0
    for r in rpms:
        i = r.index
        if i > 3 or seen & (1 << i):
            return None
        seen |= 1 << i
        out[WS_RPM1 + i] = r.frequency
    return out if seen == 0b1111 else None


# --------------------------------------------------------------------------- actuators
@njit(cache=True)
def encode_actuators_into(w_cmd, w_max, out):
    """Rotor speed commands (4, rad/s) -> normalised controls (float32, 4) in place."""
    for i in range(4):
        c = w_cmd[i] / w_max
        if not c > 0.0:   # also NaN
            c = 0.0
        elif c > 1.0:
            c = 1.0
        out[i] = c


_MSG_ID_HIL_ACTUATOR_CONTROLS = 93   # common.xml; checked against pymavlink in the tests
_CRC_EXTRA_HIL_ACTUATOR_CONTROLS = 47
_HIL_ACTUATOR_CONTROLS_LEN = 81      # u64 time_usec, u64 flags, 16 floats, u8 mode
ACTUATOR_DATAGRAM_MAX = 12 + _HIL_ACTUATOR_CONTROLS_LEN


@njit(cache=True)
def pack_actuator_datagram(controls, time_usec, flags, mode, seq, sysid, compid, out):
    """HIL_ACTUATOR_CONTROLS (``controls[0..3]`` from ``controls``, float32; the other 12 zero;
    ``flags``, ``mode`` as MAVLink's) as one unsigned MAVLink 2 frame with sequence ``seq`` into
    ``out`` (uint8, >= ACTUATOR_DATAGRAM_MAX). Returns its length."""
    payload = np.zeros(_HIL_ACTUATOR_CONTROLS_LEN, dtype=np.uint8)
    head = np.empty(2, dtype=np.uint64)
    head[0] = time_usec
    head[1] = flags
    payload[0:16] = head.view(np.uint8)
    values = np.zeros(16, dtype=np.float32)
    values[0:4] = controls[0:4]
    payload[16:80] = values.view(np.uint8)
    payload[80] = mode
    return frame_v2(out, 0, payload, _HIL_ACTUATOR_CONTROLS_LEN, seq, sysid, compid,
                    _MSG_ID_HIL_ACTUATOR_CONTROLS, _CRC_EXTRA_HIL_ACTUATOR_CONTROLS)


def encode_actuators(w_cmd, w_max: float) -> np.ndarray:
    """Rotor speed commands (4, rad/s) -> HIL_ACTUATOR_CONTROLS controls[0..3] (float32),
    w / w_max clipped to [0, 1] (w_max = MDL_W_MAX)."""
    out = np.empty(N_WIRE_ACTUATORS, dtype=np.float32)
    encode_actuators_into(np.asarray(w_cmd, dtype=np.float64), float(w_max), out)
    return out


# --------------------------------------------------------------------------- telemetry
NED_SIGNS = np.array([1.0, -1.0, -1.0] * 4)
"""Paper frame (z up, the 12 first entries of the measurement) -> NED position, velocity,
roll/pitch/yaw and FRD rates, entry by entry: ``meas[:12] * NED_SIGNS`` is :func:`ned_state`
as one array (the zenoh topics' fast path)."""


@njit(cache=True)
def measured_f4_into(meas, w_cmd, out):
    """The zenoh measurement topics' float32 values of a step in one call (0.8 us hot, where
    four numpy calls took about 3): ``out[0:12]`` ``meas[:12] * NED_SIGNS`` (NED position,
    velocity, roll/pitch/yaw, FRD rates), ``out[12:16]`` the rotor speed commands ``w_cmd``
    (rad/s), ``out[16:20]`` the ESC-reported speeds ``meas[12:16]`` (rad/s)."""
    for i in range(12):
        out[i] = meas[i] * NED_SIGNS[i]
    for i in range(4):
        out[12 + i] = w_cmd[i]
        out[16 + i] = meas[12 + i]


def ned_state(meas) -> dict:
    """Paper-frame state (the 16-vector) -> NED position/velocity, roll/pitch/yaw, FRD rates."""
    m = meas
    return dict(pos=(float(m[0]), -float(m[1]), -float(m[2])),
                vel=(float(m[3]), -float(m[4]), -float(m[5])),
                att=(float(m[6]), -float(m[7]), -float(m[8])),
                rates=(float(m[9]), -float(m[10]), -float(m[11])))


HOME = (HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M)


def local_to_global(x: float, y: float, z: float, home=None) -> tuple[float, float, float]:
    """Paper-frame position (m) -> (lat deg, lon deg, alt AMSL m) about ``home`` = (lat deg,
    lon deg, alt AMSL m) of the local origin (default :data:`HOME`)."""
    h_lat, h_lon, h_alt = HOME if home is None else home
    north, east = x, -y
    lat = h_lat + math.degrees(north / EARTH_RADIUS_M)
    lon = h_lon + math.degrees(east / (EARTH_RADIUS_M * math.cos(math.radians(h_lat))))
    return lat, lon, h_alt + z


def global_to_local(lat: float, lon: float, alt_rel: float, home=None) -> tuple[float, float, float]:
    """(lat deg, lon deg, altitude above home m) -> paper-frame position (m) about ``home``."""
    h_lat, h_lon, _ = HOME if home is None else home
    north = math.radians(lat - h_lat) * EARTH_RADIUS_M
    east = math.radians(lon - h_lon) * EARTH_RADIUS_M * math.cos(math.radians(h_lat))
    return north, -east, alt_rel


def ned_to_local(n: float, e: float, d: float) -> tuple[float, float, float]:
    """A local NED point (m) -> paper frame (0.0 - v, so a zero stays +0.0)."""
    return float(n) + 0.0, 0.0 - float(e), 0.0 - float(d)


def mission_position(frame: int, x: float, y: float, z: float, home=None) -> tuple[float, float, float]:
    """A mission item's position -> paper frame (m); NaN where the item gives none.

    ``frame``: MAV_FRAME_LOCAL_NED (1): x, y, z metres NED; MAV_FRAME_GLOBAL (0) /
    GLOBAL_INT (5): x, y degrees, z metres AMSL; GLOBAL_RELATIVE_ALT (3) / _INT (6): z above
    home; anything else (MAV_FRAME_MISSION): no position. ``home``: as :func:`local_to_global`."""
    nan = math.nan
    if frame == 1:
        return ned_to_local(x, y, z)
    if frame in (0, 3, 5, 6):
        rel = z if frame in (3, 6) else z - (HOME if home is None else home)[2]
        if math.isfinite(x) and math.isfinite(y):
            px, py, _ = global_to_local(x, y, 0.0, home)
            return px, py, rel
        return nan, nan, rel
    return nan, nan, nan


def yaw_ned_to_psi(yaw: float) -> float:
    return -float(yaw)
