"""The plant's side of the MAVLink boundary: the ONLY place where the plant converts
between its paper frame (z up, body z along thrust) and MAVLink's NED / FRD.

Frame mapping (both directions): N = x, E = -y, D = -z; body FRD = (x_b, -y_b, -z_b).
So roll_ned = phi, pitch_ned = -theta, yaw_ned = -psi; rates FRD = (p, -q, -r);
velocities NED = (vx, -vy, -vz). Forces and positions map like positions.

Sensor wire vector (float32, length :data:`N_WIRE_SENSORS`): exactly the MAVLink field
values the plant sends each control tick, in one UDP datagram holding five frames::

    index  field                                   message
    0-2    x, y, z            (m, NED)             ODOMETRY  frame_id = MAV_FRAME_LOCAL_NED
    3-6    q = w, x, y, z     (FRD -> NED)         ODOMETRY
    7-9    vx, vy, vz         (m/s, NED)           ODOMETRY  child_frame_id = MAV_FRAME_LOCAL_NED
    10-12  rollspeed, pitchspeed, yawspeed (rad/s, body FRD)   ODOMETRY
    13-16  frequency of rotor 1..4 (rpm)           RAW_RPM, index 0..3 (one frame each)

ODOMETRY's ``time_usec`` is the simulation clock (control tick * 2000 us); both covariances
are "unknown" (first element NaN); reset_counter, estimator_type, quality are 0.
Rotor speeds travel as RAW_RPM because ESC_STATUS (291) is not in the common dialect of
the pymavlink this project uses; RAW_RPM is common's "RPM sensor data" (float rpm).

Actuator wire vector (float32, 4): HIL_ACTUATOR_CONTROLS ``controls[0..3]`` = rotor speed
command of rotor 1..4 divided by the airframe's w_max, in [0, 1] (the autopilot divides by
its MDL_W_MAX parameter; both are 400 rad/s by default).

The in-process transport calls the same functions as the UDP nodes
(:func:`encode_sensors`, then the autopilot's ``decode_sensors``; the autopilot's
``encode_actuators``, then :func:`decode_actuators`), so both round at the same boundary and
give bit-identical trajectories. The UDP node packs the float32 values unchanged.

:func:`pack_sensor_datagram` writes the five MAVLink 2 frames (unsigned) itself, byte for
byte what pymavlink's ``pack`` gives (tests check it), in about 1 us instead of pymavlink's
30 us; everything else the plant sends goes through pymavlink. :func:`unpack_actuator_datagram`
reads the autopilot's usual answer (one unsigned HIL_ACTUATOR_CONTROLS frame) in about 1 us
instead of pymavlink's 20 (70 in the paced loop); anything else goes to pymavlink.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ftsitl.x25 import frame_v2, read_frame_v2

N_WIRE_SENSORS = 17
(WS_X, WS_Y, WS_Z, WS_QW, WS_QX, WS_QY, WS_QZ, WS_VX, WS_VY, WS_VZ,
 WS_ROLLSPEED, WS_PITCHSPEED, WS_YAWSPEED, WS_RPM1, WS_RPM2, WS_RPM3, WS_RPM4) = range(17)
N_WIRE_ACTUATORS = 4

RAD_S_TO_RPM = 60.0 / (2.0 * math.pi)

# MAVLink constants used by the packer (common.xml; checked against pymavlink in the tests)
MSG_ID_ODOMETRY = 331
CRC_EXTRA_ODOMETRY = 91
MSG_ID_RAW_RPM = 339
CRC_EXTRA_RAW_RPM = 199
MAV_FRAME_LOCAL_NED = 1
ODOMETRY_PAYLOAD_LEN = 233   # u64 + 55 floats + 5 bytes
N_SENSOR_FRAMES = 5          # ODOMETRY + 4 x RAW_RPM
SENSOR_DATAGRAM_MAX = 12 + ODOMETRY_PAYLOAD_LEN + 4 * (12 + 5)
MSG_ID_HIL_ACTUATOR_CONTROLS = 93
CRC_EXTRA_HIL_ACTUATOR_CONTROLS = 47
HIL_ACTUATOR_CONTROLS_LEN = 81   # u64 time_usec, u64 flags, 16 floats, u8 mode


# --------------------------------------------------------------------------- sensors
@numba.njit(cache=True)
def encode_sensors_into(meas, out):
    """Paper-frame measurement (16) -> sensor wire vector (float32, 17) in place."""
    roll = meas[6]
    pitch = -meas[7]
    yaw = -meas[8]
    cr = math.cos(0.5 * roll)
    sr = math.sin(0.5 * roll)
    cp = math.cos(0.5 * pitch)
    sp = math.sin(0.5 * pitch)
    cy = math.cos(0.5 * yaw)
    sy = math.sin(0.5 * yaw)
    out[WS_X] = meas[0]
    out[WS_Y] = -meas[1]
    out[WS_Z] = -meas[2]
    out[WS_QW] = cr * cp * cy + sr * sp * sy
    out[WS_QX] = sr * cp * cy - cr * sp * sy
    out[WS_QY] = cr * sp * cy + sr * cp * sy
    out[WS_QZ] = cr * cp * sy - sr * sp * cy
    out[WS_VX] = meas[3]
    out[WS_VY] = -meas[4]
    out[WS_VZ] = -meas[5]
    out[WS_ROLLSPEED] = meas[9]
    out[WS_PITCHSPEED] = -meas[10]
    out[WS_YAWSPEED] = -meas[11]
    for i in range(4):
        out[WS_RPM1 + i] = meas[12 + i] * RAD_S_TO_RPM


def encode_sensors(meas) -> np.ndarray:
    """Paper-frame measurement (16: x..r, w1..w4 rad/s) -> new float32 sensor wire vector (17)."""
    out = np.empty(N_WIRE_SENSORS, dtype=np.float32)
    encode_sensors_into(np.asarray(meas, dtype=np.float64), out)
    return out


# --------------------------------------------------------------------------- actuators
@numba.njit(cache=True)
def decode_actuators_into(controls, w_max, out):
    """controls (>= 4, normalised) -> rotor speed commands (rad/s) in out (4).

    Each control is clipped to [0, 1] (NaN counts as 0: a broken command stops the rotor)."""
    for i in range(4):
        c = float(controls[i])
        if not c > 0.0:   # also NaN
            c = 0.0
        elif c > 1.0:
            c = 1.0
        out[i] = c * w_max


def decode_actuators(controls_f32, w_max: float) -> np.ndarray:
    """HIL_ACTUATOR_CONTROLS controls[0..3] (float32) -> rotor speed commands (4, rad/s)."""
    out = np.empty(4)
    decode_actuators_into(np.asarray(controls_f32, dtype=np.float32), float(w_max), out)
    return out


def actuators_from_message(msg) -> np.ndarray:
    """The actuator wire vector (float32, 4) of a decoded HIL_ACTUATOR_CONTROLS message."""
    return np.array(msg.controls[:N_WIRE_ACTUATORS], dtype=np.float32)


# --------------------------------------------------------------------------- framing
@numba.njit(cache=True)
def pack_sensor_datagram(wire, time_usec, seq, sysid, compid, out):
    """The sensor datagram of one control tick into out (uint8, >= SENSOR_DATAGRAM_MAX):
    ODOMETRY then RAW_RPM index 0..3, sequence numbers seq .. seq+4. Returns its length."""
    payload = np.zeros(ODOMETRY_PAYLOAD_LEN, dtype=np.uint8)
    head = np.empty(1, dtype=np.uint64)
    head[0] = time_usec
    payload[0:8] = head.view(np.uint8)
    floats = np.zeros(55, dtype=np.float32)
    floats[0:13] = wire[0:13]          # x y z, q[4], vx vy vz, rates: ODOMETRY's field order
    floats[13] = np.nan                # pose_covariance[0]: unknown
    floats[34] = np.nan                # velocity_covariance[0]: unknown
    payload[8:228] = floats.view(np.uint8)
    payload[228] = MAV_FRAME_LOCAL_NED   # frame_id
    payload[229] = MAV_FRAME_LOCAL_NED   # child_frame_id (velocity frame)
    pos = frame_v2(out, 0, payload, ODOMETRY_PAYLOAD_LEN, seq, sysid, compid,
                   MSG_ID_ODOMETRY, CRC_EXTRA_ODOMETRY)
    rpm = np.empty(1, dtype=np.float32)
    small = np.zeros(5, dtype=np.uint8)
    for i in range(4):
        rpm[0] = wire[WS_RPM1 + i]
        small[0:4] = rpm.view(np.uint8)
        small[4] = i
        pos = frame_v2(out, pos, small, 5, seq + 1 + i, sysid, compid, MSG_ID_RAW_RPM, CRC_EXTRA_RAW_RPM)
    return pos


@numba.njit(cache=True)
def unpack_actuator_datagram(buf, sysid, controls, mode_flags):
    """One datagram (uint8 array) -> the ``time_usec`` of its HIL_ACTUATOR_CONTROLS, its
    ``controls[0..3]`` in ``controls`` (float32, 4) and [mode, flags] in ``mode_flags``
    (int64, 2); -1 (the outputs untouched) unless ``buf`` is exactly one unsigned MAVLink 2
    HIL_ACTUATOR_CONTROLS frame from system ``sysid`` (any component) with a good checksum.
    The same values as pymavlink's parse (MAVLink 2 trailing zeros restored); what it refuses
    is pymavlink's to read."""
    payload = np.empty(HIL_ACTUATOR_CONTROLS_LEN, dtype=np.uint8)
    end = read_frame_v2(buf, 0, buf.shape[0], MSG_ID_HIL_ACTUATOR_CONTROLS,
                        CRC_EXTRA_HIL_ACTUATOR_CONTROLS, HIL_ACTUATOR_CONTROLS_LEN, payload)
    if end != buf.shape[0] or buf[5] != sysid:
        return -1
    head = payload[0:16].copy().view(np.int64)
    if head[0] < 0:
        return -1
    controls[:] = payload[16:32].copy().view(np.float32)
    mode_flags[0] = payload[80]
    mode_flags[1] = head[1]
    return head[0]


# --------------------------------------------------------------------------- ground truth, forces
#: Origin of the global coordinates in HIL_STATE_QUATERNION (PX4 SITL's default home;
#: the autopilot uses the same one).
HOME_LAT_DEG = 47.397742
HOME_LON_DEG = 8.545594
HOME_ALT_M = 488.0
EARTH_RADIUS_M = 6371000.0


def hil_state_quaternion_fields(truth) -> tuple:
    """Noiseless 16-vector (paper frame) -> the HIL_STATE_QUATERNION fields after time_usec:
    (attitude_quaternion, rollspeed, pitchspeed, yawspeed, lat degE7, lon degE7, alt mm AMSL,
    vx, vy, vz cm/s NED, ind_airspeed, true_airspeed, xacc, yacc, zacc (0: not simulated))."""
    t = np.asarray(truth, dtype=np.float64)
    w = np.empty(N_WIRE_SENSORS, dtype=np.float32)
    encode_sensors_into(t, w)
    lat = HOME_LAT_DEG + math.degrees(float(w[WS_X]) / EARTH_RADIUS_M)
    lon = HOME_LON_DEG + math.degrees(float(w[WS_Y]) / (EARTH_RADIUS_M * math.cos(math.radians(HOME_LAT_DEG))))
    cm = [max(-32767, min(32767, int(round(float(v) * 100)))) for v in w[WS_VX:WS_VZ + 1]]
    return ([float(v) for v in w[WS_QW:WS_QZ + 1]], float(w[WS_ROLLSPEED]), float(w[WS_PITCHSPEED]),
            float(w[WS_YAWSPEED]), int(round(lat * 1e7)), int(round(lon * 1e7)),
            int(round((HOME_ALT_M - float(w[WS_Z])) * 1000)), *cm, 0, 0, 0, 0, 0)


def force_ned_to_paper(fn: float, fe: float, fd: float) -> tuple[float, float, float]:
    """A world force given north/east/down (MAVLink convention) -> paper frame (x, y, z up)."""
    return (float(fn), -float(fe), -float(fd))


def force_paper_to_ned(fx: float, fy: float, fz: float) -> tuple[float, float, float]:
    return (float(fx), -float(fy), -float(fz))
