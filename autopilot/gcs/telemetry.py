"""Telemetry the autopilot streams to ground stations: pure message builders.

Each function takes values (the :class:`autopilot.vehicle.Autopilot`, the last measurement,
link health, home) and returns pymavlink message objects; the node packs and sends them.
Frame conversions come from :mod:`autopilot.wire`.

What is sent. Rates are of SIMULATION time (the control ticks, like PX4 on sim time), so in
lockstep faster than real time a ground station gets the same samples per simulated second;
HEARTBEAT alone is paced by the wall clock (1 Hz) so clients never drop the link. Every rate
but HEARTBEAT's can be changed with MAV_CMD_SET_MESSAGE_INTERVAL, and every message below can
be asked for once with MAV_CMD_REQUEST_MESSAGE (see ``node/telemetry.py``, :data:`DEFAULT_RATES_HZ`):

* HEARTBEAT 1 Hz wall: MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, PX4 custom_mode = main << 16 |
  sub << 24 (AUTO = 4 with TAKEOFF 2, LOITER 3, MISSION 4, RTL 5, LAND 6; OFFBOARD = 6),
  base_mode = CUSTOM_MODE_ENABLED | STABILIZE | GUIDED | AUTO (auto modes) | SAFETY_ARMED.
  system_status: BOOT before sensor data, STANDBY disarmed, ACTIVE armed, CRITICAL armed with
  a rotor judged lost (flying on three), EMERGENCY armed without sensor data or after the
  plant announced a crash.
* SYS_STATUS 1 Hz and at once on a health change: sensors present/enabled/health (gyro,
  accel, mag, baro, GPS, AHRS: healthy while sensor data arrive), control bits, motor outputs
  (unhealthy after a rotor loss: the motor-failure flag), battery, PREARM_CHECK (healthy when
  arming would pass); battery 16.8 V / 100 % (there is no battery model).
* EXTENDED_SYS_STATE 1 Hz: landed state (ON_GROUND, TAKEOFF, IN_AIR, LANDING).
* ATTITUDE 10 Hz, ATTITUDE_QUATERNION 5 Hz, LOCAL_POSITION_NED 10 Hz, GLOBAL_POSITION_INT
  5 Hz (home = the HOME_LAT / HOME_LON / HOME_ALT parameters), HOME_POSITION 0.5 Hz.
* BATTERY_STATUS 0.5 Hz (a full 4S pack, see above).
* Rotor speeds 5 Hz: RAW_RPM index 0..3 = measured speed of rotor 1..4 in rpm (ESC_STATUS /
  ESC_INFO are not in the common dialect of the pymavlink used here; RAW_RPM is).
* FDD state 10 Hz (``docs/fdd.md``): NAMED_VALUE_FLOAT "FDD_L1".."FDD_L4" (estimated loss
  of effectiveness of rotors 1..4, 0 healthy, 1 lost; while the FT law flies for a rotor it
  reads 1.0), "FDD_STAT" (decision statistic over its threshold; 1 decides), "FDD_LOSS" (loss
  estimate of the candidate, "FDD_LOSSC" from the data after the switch alone) and
  NAMED_VALUE_INT "FDD_LOST" (rotor the FT law flies for, 0 none), "FDD_STATE" (0 monitoring,
  2 switched and waiting for the confirmation, 3 confirmed), "FDD_CAND"
  (candidate rotor, 0 none), "FDD_NREV" (switches reverted for want of a confirmation).
* MISSION_CURRENT 1 Hz and on every change, MISSION_ITEM_REACHED when an item is reached.
* AUTOPILOT_VERSION on request only (capabilities MAVLINK2, MISSION_INT, MISSION_FLOAT,
  COMMAND_INT, PARAM_FLOAT, PARAM_ENCODE_BYTEWISE, SET_POSITION_TARGET_LOCAL_NED).
* STATUSTEXT for the events of :meth:`Autopilot.pop_events` (:func:`event_texts`); texts
  longer than 50 bytes go as MAVLink 2 chunks (:func:`statustexts`: same non-zero ``id``,
  ``chunk_seq`` 0, 1, ..., the last chunk shorter than 50 bytes, empty if need be).
"""

from __future__ import annotations

import math

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.modes import PX4_MAIN_AUTO, PX4_MAIN_OFFBOARD
from ftsitl.mavlink.modes import custom_mode as _custom_mode
from ftsitl.mavlink.text import STATUSTEXT_LEN, statustext, statustexts  # noqa: F401 (re-exported)

from .. import wire
from ..flight.navigator import Mode

PX4_SUB = {Mode.TAKEOFF: 2, Mode.HOLD: 3, Mode.MISSION: 4, Mode.RTL: 5, Mode.LAND: 6}

SENSOR_BITS = (mavlink2.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink2.MAV_SYS_STATUS_SENSOR_3D_ACCEL
               | mavlink2.MAV_SYS_STATUS_SENSOR_3D_MAG | mavlink2.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
               | mavlink2.MAV_SYS_STATUS_SENSOR_GPS | mavlink2.MAV_SYS_STATUS_AHRS)
CONTROL_BITS = (mavlink2.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
                | mavlink2.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                | mavlink2.MAV_SYS_STATUS_SENSOR_YAW_POSITION
                | mavlink2.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
                | mavlink2.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL)
MOTOR_BIT = mavlink2.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
PREARM_BIT = mavlink2.MAV_SYS_STATUS_PREARM_CHECK
BATTERY_BIT = mavlink2.MAV_SYS_STATUS_SENSOR_BATTERY
PRESENT_BITS = SENSOR_BITS | CONTROL_BITS | MOTOR_BIT | PREARM_BIT | BATTERY_BIT

CAPABILITIES = (mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mavlink2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED)
FLIGHT_SW_VERSION = (0 << 24) | (5 << 16) | (0 << 8) | 0xFF    # 0.5.0 release (PX4 layout)
BATTERY_CELLS = 4
CELL_MV = 4200
DEFAULT_RATES_HZ = {   # message id -> rate (Hz of simulation time); HEARTBEAT is 1 Hz wall
    mavlink2.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE: 10.0,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 5.0,
    mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 10.0,
    mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
    mavlink2.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
    mavlink2.MAVLINK_MSG_ID_RAW_RPM: 5.0,                # 4 messages each time
    mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 10.0,     # the FDD state (fdd_state), float and int values
    mavlink2.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
}
ONE_SHOT = frozenset({mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION})


def px4_mode(mode: Mode) -> tuple[int, int]:
    """(main, sub) of PX4's custom mode for a navigator mode."""
    if mode == Mode.OFFBOARD:
        return PX4_MAIN_OFFBOARD, 0
    return PX4_MAIN_AUTO, PX4_SUB[mode]


def custom_mode(mode: Mode) -> int:
    return _custom_mode(*px4_mode(mode))


def system_status(ap, have_sensors: bool, sensors_lost: bool, crashed: bool = False) -> int:
    if not have_sensors:
        return mavlink2.MAV_STATE_BOOT
    armed = ap.core.armed
    if crashed or (armed and sensors_lost):
        return mavlink2.MAV_STATE_EMERGENCY
    if armed and ap.lost_rotor:
        return mavlink2.MAV_STATE_CRITICAL
    return mavlink2.MAV_STATE_ACTIVE if armed else mavlink2.MAV_STATE_STANDBY


def heartbeat(mav, ap, have_sensors: bool, sensors_lost: bool, crashed: bool = False):
    base = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink2.MAV_MODE_FLAG_STABILIZE_ENABLED \
        | mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED
    if ap.mode != Mode.OFFBOARD:
        base |= mavlink2.MAV_MODE_FLAG_AUTO_ENABLED
    if ap.armed:
        base |= mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    return mav.heartbeat_encode(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4, base,
                                custom_mode(ap.mode), system_status(ap, have_sensors, sensors_lost, crashed))


def health_bits(ap, sensors_ok: bool) -> int:
    bits = CONTROL_BITS | BATTERY_BIT
    if sensors_ok:
        bits |= SENSOR_BITS
        if ap.prearm_check()[0] or ap.armed:
            bits |= PREARM_BIT
    if not ap.lost_rotor:
        bits |= MOTOR_BIT
    return bits


def sys_status(mav, ap, sensors_ok: bool, load_permille: int = 0, errors_comm: int = 0):
    return mav.sys_status_encode(PRESENT_BITS, PRESENT_BITS, health_bits(ap, sensors_ok),
                                 max(0, min(1000, int(load_permille))), BATTERY_CELLS * CELL_MV, -1, 100, 0,
                                 min(0xFFFF, int(errors_comm)), 0, 0, 0, 0)


def extended_sys_state(mav, ap, meas):
    if not ap.armed or ap.nav.landed:
        landed = mavlink2.MAV_LANDED_STATE_ON_GROUND
    elif ap.mode == Mode.TAKEOFF and meas[2] < 0.5:
        landed = mavlink2.MAV_LANDED_STATE_TAKEOFF
    elif ap.mode == Mode.LAND:
        landed = mavlink2.MAV_LANDED_STATE_LANDING
    else:
        landed = mavlink2.MAV_LANDED_STATE_IN_AIR
    return mav.extended_sys_state_encode(mavlink2.MAV_VTOL_STATE_MC, landed)


def attitude(mav, time_boot_ms: int, meas):
    s = wire.ned_state(meas)
    return mav.attitude_encode(time_boot_ms, *s["att"], *s["rates"])


def attitude_quaternion(mav, time_boot_ms: int, meas):
    s = wire.ned_state(meas)
    return mav.attitude_quaternion_encode(time_boot_ms, *euler_to_quaternion(*s["att"]), *s["rates"],
                                          [0.0, 0.0, 0.0, 0.0])


def euler_to_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of the ZYX Euler angles (NED, FRD body)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def local_position_ned(mav, time_boot_ms: int, meas):
    s = wire.ned_state(meas)
    return mav.local_position_ned_encode(time_boot_ms, *s["pos"], *s["vel"])


def global_position_int(mav, time_boot_ms: int, meas, home=None):
    s = wire.ned_state(meas)
    lat, lon, alt = wire.local_to_global(meas[0], meas[1], meas[2], home)
    vn, ve, vd = (max(-32767, min(32767, int(round(v * 100)))) for v in s["vel"])
    hdg = int(round(math.degrees(s["att"][2]) % 360.0 * 100)) % 36000
    return mav.global_position_int_encode(time_boot_ms, int(round(lat * 1e7)), int(round(lon * 1e7)),
                                          int(round(alt * 1000)), int(round(meas[2] * 1000)),
                                          vn, ve, vd, hdg)


def home_position(mav, home, time_usec: int = 0):
    """HOME_POSITION: the local origin (home = (lat deg, lon deg, alt AMSL m)), local 0, 0, 0."""
    lat, lon, alt = home
    return mav.home_position_encode(int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)),
                                    0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, int(time_usec))


def battery_status(mav):
    volts = [CELL_MV] * BATTERY_CELLS + [0xFFFF] * (10 - BATTERY_CELLS)
    return mav.battery_status_encode(0, mavlink2.MAV_BATTERY_FUNCTION_ALL, mavlink2.MAV_BATTERY_TYPE_LIPO,
                                     0x7FFF, volts, -1, -1, -1, 100)


def raw_rpm(mav, meas) -> list:
    """RAW_RPM index 0..3: measured rotor speeds 1..4 in rpm."""
    k = 60.0 / (2.0 * math.pi)
    return [mav.raw_rpm_encode(i, float(meas[12 + i]) * k) for i in range(4)]


def autopilot_version(mav, sysid: int):
    return mav.autopilot_version_encode(CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, b"\0" * 8, b"\0" * 8,
                                        b"\0" * 8, 0, 0, int(sysid), b"\0" * 18)


def mission_current(mav, nav):
    """MISSION_CURRENT from the navigator: seq of the current item (the last one when done),
    total (UINT16_MAX without a mission) and MISSION_STATE."""
    items = nav.items
    if not items:
        return mav.mission_current_encode(0, 0xFFFF, mavlink2.MISSION_STATE_NO_MISSION, 0)
    if nav.mission_finished or nav.current >= len(items):
        seq, state = items[-1].seq, mavlink2.MISSION_STATE_COMPLETE
    else:
        seq = items[nav.current].seq
        state = mavlink2.MISSION_STATE_ACTIVE if nav.mode == Mode.MISSION else (
            mavlink2.MISSION_STATE_NOT_STARTED if nav.current == 0 else mavlink2.MISSION_STATE_PAUSED)
    return mav.mission_current_encode(seq, len(items), state, 0)


def fdd_state(mav, time_boot_ms: int, ap) -> list:
    """The FDD's state (module doc): NAMED_VALUE_FLOAT FDD_L1..4, FDD_STAT, FDD_LOSS, FDD_LOSSC,
    NAMED_VALUE_INT FDD_LOST, FDD_STATE, FDD_CAND, FDD_NREV."""
    loe = ap.loss_of_effectiveness
    lost = int(ap.lost_rotor)
    if 1 <= lost <= 4:
        loe[lost - 1] = 1.0      # the FT law flies for that rotor: it counts as lost
    fdd = ap.fdd_status
    out = [mav.named_value_float_encode(time_boot_ms, f"FDD_L{i + 1}".encode(), float(loe[i]))
           for i in range(4)]
    for name, key in ((b"FDD_STAT", "statistic"), (b"FDD_LOSS", "loss"), (b"FDD_LOSSC", "loss_after")):
        out.append(mav.named_value_float_encode(time_boot_ms, name, float(fdd[key])))
    out.append(mav.named_value_int_encode(time_boot_ms, b"FDD_LOST", lost))
    for name, key in ((b"FDD_STATE", "state"), (b"FDD_CAND", "candidate"), (b"FDD_NREV", "reverts")):
        out.append(mav.named_value_int_encode(time_boot_ms, name, int(fdd[key])))
    return out


def event_texts(events) -> list[tuple[int, str]]:
    """(severity, text) for the events of Autopilot.pop_events() worth telling the pilot."""
    out = []
    for ev in events:
        kind = ev[0]
        if kind == "fdd":
            out.append((mavlink2.MAV_SEVERITY_CRITICAL,
                        f"FDD: rotor {ev[1]} lost, FT control from t={ev[2]:.3f}s"))
        elif kind == "fdd_confirmed":
            out.append((mavlink2.MAV_SEVERITY_CRITICAL,
                        f"FDD: rotor {ev[1]} loss confirmed at t={ev[2]:.3f}s (loss {ev[3]:.2f})"))
        elif kind == "fdd_reverted":
            out.append((mavlink2.MAV_SEVERITY_WARNING,
                        f"FDD: rotor {ev[1]} loss not confirmed (loss {ev[3]:.2f}), back to the "
                        f"fault-free law at t={ev[2]:.3f}s"))
        elif kind == "mode":
            mode = ev[1]
            out.append((mavlink2.MAV_SEVERITY_INFO, f"Mode: {getattr(mode, 'value', mode)}"))
        elif kind == "armed":
            out.append((mavlink2.MAV_SEVERITY_INFO, "Armed"))
        elif kind == "disarmed":
            out.append((mavlink2.MAV_SEVERITY_INFO, "Disarmed"))
        elif kind == "takeoff_done":
            out.append((mavlink2.MAV_SEVERITY_INFO, "Takeoff complete"))
        elif kind == "landed":
            out.append((mavlink2.MAV_SEVERITY_INFO, "Landed"))
        elif kind == "rebooted":
            out.append((mavlink2.MAV_SEVERITY_NOTICE, "Rebooted: flight software started again"))
        elif kind == "mission_finished":
            out.append((mavlink2.MAV_SEVERITY_INFO, "Mission finished"))
        elif kind == "item_reached":
            out.append((mavlink2.MAV_SEVERITY_INFO, f"Reached mission item {ev[1]}"))
        elif kind == "rotor_lost":
            out.append((mavlink2.MAV_SEVERITY_CRITICAL,
                        f"Controller switched to the fault-tolerant law: flying on three rotors "
                        f"(rotor {ev[1]} lost)"))
        elif kind == "resumed":
            out.append((mavlink2.MAV_SEVERITY_WARNING,
                        f"Restarted in the air: took over, mode {getattr(ev[1], 'value', ev[1])}"))
        elif kind == "geofence":
            out.append((mavlink2.MAV_SEVERITY_CRITICAL, ev[1]))
        elif kind == "failsafe":
            mode = ev[2]
            what = f"-> {getattr(mode, 'value', mode)}" if mode is not None else "(no action)"
            out.append((mavlink2.MAV_SEVERITY_CRITICAL, f"Failsafe: {ev[1]} {what}"))
    return out
