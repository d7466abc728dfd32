"""Telemetry the autopilot streams to ground stations: pure message builders.

Each function takes values (the :class:`autopilot.vehicle.Autopilot`, the last measurement,
link health) and returns pymavlink message objects; the node packs and sends them. Frame
conversions come from :mod:`autopilot.wire`.

What is sent (rates are wall clock, set by the node):

* HEARTBEAT 1 Hz: MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, PX4 custom_mode = main << 16 |
  sub << 24 (AUTO = 4 with TAKEOFF 2, LOITER 3, MISSION 4, RTL 5, LAND 6; OFFBOARD = 6),
  base_mode = CUSTOM_MODE_ENABLED | STABILIZE | GUIDED | AUTO (auto modes) | SAFETY_ARMED.
  system_status: BOOT before sensor data, STANDBY disarmed, ACTIVE armed, CRITICAL armed with
  a rotor judged lost (flying on three), EMERGENCY armed without sensor data.
* SYS_STATUS 1 Hz and at once on a health change: sensors present/enabled/health (gyro,
  accel, mag, baro, GPS, AHRS: healthy while sensor data arrive), control bits, motor outputs
  (unhealthy after a rotor loss), PREARM_CHECK (healthy when arming would pass).
* EXTENDED_SYS_STATE 1 Hz: landed state.
* ATTITUDE 20 Hz, LOCAL_POSITION_NED and GLOBAL_POSITION_INT 10 Hz (home = wire.HOME_*).
* FDD state 10 Hz: NAMED_VALUE_FLOAT "FDD_L1".."FDD_L4" (loss of effectiveness of rotors
  1..4, 0 healthy, 1 lost) and NAMED_VALUE_INT "FDD_LOST" (rotor judged lost, 0 none).
* STATUSTEXT for the events of :meth:`Autopilot.pop_events` (:func:`event_texts`).
"""

from __future__ import annotations

import math
import os

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from .. import wire  # noqa: E402
from ..flight.navigator import Mode  # noqa: E402

PX4_MAIN_AUTO = 4
PX4_MAIN_OFFBOARD = 6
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
PRESENT_BITS = SENSOR_BITS | CONTROL_BITS | MOTOR_BIT | PREARM_BIT


def px4_mode(mode: Mode) -> tuple[int, int]:
    """(main, sub) of PX4's custom mode for a navigator mode."""
    if mode == Mode.OFFBOARD:
        return PX4_MAIN_OFFBOARD, 0
    return PX4_MAIN_AUTO, PX4_SUB[mode]


def custom_mode(mode: Mode) -> int:
    main, sub = px4_mode(mode)
    return (main << 16) | (sub << 24)


def system_status(ap, have_sensors: bool, sensors_lost: bool) -> int:
    if not have_sensors:
        return mavlink2.MAV_STATE_BOOT
    armed = ap.core.armed
    if armed and sensors_lost:
        return mavlink2.MAV_STATE_EMERGENCY
    if armed and ap.lost_rotor:
        return mavlink2.MAV_STATE_CRITICAL
    return mavlink2.MAV_STATE_ACTIVE if armed else mavlink2.MAV_STATE_STANDBY


def heartbeat(mav, ap, have_sensors: bool, sensors_lost: bool):
    base = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink2.MAV_MODE_FLAG_STABILIZE_ENABLED \
        | mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED
    if ap.mode != Mode.OFFBOARD:
        base |= mavlink2.MAV_MODE_FLAG_AUTO_ENABLED
    if ap.armed:
        base |= mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    return mav.heartbeat_encode(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4, base,
                                custom_mode(ap.mode), system_status(ap, have_sensors, sensors_lost))


def health_bits(ap, sensors_ok: bool) -> int:
    bits = CONTROL_BITS
    if sensors_ok:
        bits |= SENSOR_BITS
        if ap.prearm_check()[0] or ap.armed:
            bits |= PREARM_BIT
    if not ap.lost_rotor:
        bits |= MOTOR_BIT
    return bits


def sys_status(mav, ap, sensors_ok: bool, load_permille: int = 0, errors_comm: int = 0):
    return mav.sys_status_encode(PRESENT_BITS, PRESENT_BITS, health_bits(ap, sensors_ok),
                                 max(0, min(1000, int(load_permille))), 0xFFFF, -1, -1, 0,
                                 min(0xFFFF, int(errors_comm)), 0, 0, 0, 0)


def extended_sys_state(mav, ap, meas):
    if not ap.armed:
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


def local_position_ned(mav, time_boot_ms: int, meas):
    s = wire.ned_state(meas)
    return mav.local_position_ned_encode(time_boot_ms, *s["pos"], *s["vel"])


def global_position_int(mav, time_boot_ms: int, meas):
    s = wire.ned_state(meas)
    lat, lon, alt = wire.local_to_global(meas[0], meas[1], meas[2])
    vn, ve, vd = (max(-32767, min(32767, int(round(v * 100)))) for v in s["vel"])
    hdg = int(round(math.degrees(s["att"][2]) % 360.0 * 100)) % 36000
    return mav.global_position_int_encode(time_boot_ms, int(round(lat * 1e7)), int(round(lon * 1e7)),
                                          int(round(alt * 1000)), int(round(meas[2] * 1000)),
                                          vn, ve, vd, hdg)


def fdd_state(mav, time_boot_ms: int, ap) -> list:
    loe = ap.loss_of_effectiveness
    out = [mav.named_value_float_encode(time_boot_ms, f"FDD_L{i + 1}".encode(), float(loe[i]))
           for i in range(4)]
    out.append(mav.named_value_int_encode(time_boot_ms, b"FDD_LOST", int(ap.lost_rotor)))
    return out


def statustext(mav, severity: int, text: str):
    return mav.statustext_encode(severity, text.encode("utf-8", "replace")[:50])


def event_texts(events) -> list[tuple[int, str]]:
    """(severity, text) for the events of Autopilot.pop_events() worth telling the pilot."""
    out = []
    for ev in events:
        kind = ev[0]
        if kind == "fdd":
            out.append((mavlink2.MAV_SEVERITY_CRITICAL,
                        f"FDD: rotor {ev[1]} lost, FT control from t={ev[2]:.3f}s"))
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
        elif kind == "mission_finished":
            out.append((mavlink2.MAV_SEVERITY_INFO, "Mission finished"))
        elif kind == "item_reached":
            out.append((mavlink2.MAV_SEVERITY_INFO, f"Reached mission item {ev[1]}"))
    return out
