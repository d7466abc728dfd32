"""The vehicle side of issue 5 at the protocol level: the real plant and autopilot processes on
free loopback ports, driven by ``groundstation.link.Link`` (and raw pymavlink where a test
needs to send something a well-behaved client would not). Every wait is bounded.

Covered: identity and telemetry (incl. SET_MESSAGE_INTERVAL / REQUEST_MESSAGE on the
simulation clock, sequence numbers, STATUSTEXT chunks), every command (COMMAND_LONG and
COMMAND_INT, duplicates, target component 0), the mission protocol (frames, commands, bad
items refused with the previous mission kept, a mission flown to the end), the parameter
protocol (list, read by name and index, refusals, bytewise ints, persistence across a
restart), failsafes (ground-station link loss, COM_FT_ACT after a rotor loss), the plant's
crash report and the --instance bound.
"""
from __future__ import annotations

import math
import os
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from groundstation.link import (CommandDenied, CommandUnsupported, Link, LinkTimeout,  # noqa: E402
                                MissionError, ParamRejected, heartbeat_mode, is_armed)
from ftsitl.mavlink.mission import MissionItem, deg_to_e7  # noqa: E402

R = mavlink2
ROOT = Path(__file__).resolve().parents[2]
HOME = (47.397742, 8.545594, 488.0)
NAN = float("nan")


@pytest.fixture
def vehicle(sitl_vehicles):
    """The plugin's factory: ``vehicle(speed=..., params=...)`` is a ready SitlVehicle, instance 0
    (sysid 1: the raw messages below address it)."""
    return lambda **kw: sitl_vehicles(instance=0, **kw)


def hb_of(link):
    return link.heartbeat_of()


def request(link, command, params, mtype):
    """Send a command whose answer is a message (it may come with the COMMAND_ACK)."""
    link.last.pop(mtype, None)
    link.command_long(command, params)
    return link.last.get(mtype) or wait_msg(link, lambda m: m.get_type() == mtype, 2, mtype)


def wait_msg(link, pred, timeout, what):
    m = link.wait_for(pred, timeout, raise_on_timeout=False)
    assert m is not None, f"never saw {what}"
    return m


def wait_mode(link, name, timeout, since=None):
    """The vehicle entered mode ``name``: its "Mode: NAME" STATUSTEXT since ``since`` (default:
    the last second; the command was just acknowledged) or a HEARTBEAT in that mode (faster
    than real time a mode may be over before the next 1 Hz heartbeat)."""
    since = time.monotonic() - 1.0 if since is None else since
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if any(s.time >= since and s.text == f"Mode: {name}" for s in link.statustexts):
            return
        hb = link.heartbeat_of()
        if hb is not None and heartbeat_mode(hb) == name:
            return
        link.poll(0.05)
    raise AssertionError(f"never saw mode {name}")


def wait_alt(link, pred, timeout, what):
    return wait_msg(link, lambda m: m.get_type() == "LOCAL_POSITION_NED" and pred(-m.z), timeout, what)


def wait_text(link, pred, timeout, what, since=0.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for st in link.statustexts:
            if st.time >= since and pred(st):
                return st
        link.poll(0.05)
    raise AssertionError(f"no STATUSTEXT {what}; got {[s.text for s in link.statustexts][-15:]}")


def take_off(link, alt=2.0):
    link.command_long(R.MAV_CMD_COMPONENT_ARM_DISARM, [1])
    link.command_long(R.MAV_CMD_NAV_TAKEOFF, [NAN] * 6 + [alt])
    wait_alt(link, lambda h: h > alt - 0.3, 30, f"{alt} m")


# ---------------------------------------------------------------------------- identity, telemetry
def test_identity_telemetry_intervals_and_sequence(vehicle):
    v = vehicle(speed=None)                        # unpaced lockstep: faster than real time
    with v.link() as link:
        hb = hb_of(link)
        assert (hb.type, hb.autopilot) == (R.MAV_TYPE_QUADROTOR, R.MAV_AUTOPILOT_PX4)
        assert hb.get_srcComponent() == 1 and link.target_system == 1
        # one-shot messages
        av = request(link, R.MAV_CMD_REQUEST_MESSAGE, [R.MAVLINK_MSG_ID_AUTOPILOT_VERSION], "AUTOPILOT_VERSION")
        for cap in ("MAVLINK2", "MISSION_INT", "COMMAND_INT", "PARAM_FLOAT", "SET_POSITION_TARGET_LOCAL_NED"):
            assert av.capabilities & getattr(R, f"MAV_PROTOCOL_CAPABILITY_{cap}"), cap
        hp = request(link, R.MAV_CMD_REQUEST_MESSAGE, [R.MAVLINK_MSG_ID_HOME_POSITION], "HOME_POSITION")
        assert (hp.latitude, hp.longitude, hp.altitude) == (deg_to_e7(HOME[0]), deg_to_e7(HOME[1]), 488000)
        # the streams
        need = {"SYS_STATUS", "EXTENDED_SYS_STATE", "ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED",
                "GLOBAL_POSITION_INT", "BATTERY_STATUS", "RAW_RPM", "NAMED_VALUE_FLOAT", "NAMED_VALUE_INT",
                "MISSION_CURRENT", "HOME_POSITION"}
        seen = set()
        end = time.monotonic() + 10
        while not need <= seen and time.monotonic() < end:
            seen |= {m.get_type() for m in link.poll(0.05) if m.get_srcComponent() == 1}
        assert need <= seen, need - seen
        st = link.last["SYS_STATUS"]
        for bit in ("3D_GYRO", "3D_ACCEL", "GPS", "MOTOR_OUTPUTS"):
            b = getattr(R, f"MAV_SYS_STATUS_SENSOR_{bit}")
            assert st.onboard_control_sensors_present & b and st.onboard_control_sensors_health & b, bit
        assert st.onboard_control_sensors_present & R.MAV_SYS_STATUS_PREARM_CHECK
        assert link.last["EXTENDED_SYS_STATE"].landed_state == R.MAV_LANDED_STATE_ON_GROUND
        gp = link.last["GLOBAL_POSITION_INT"]
        assert abs(gp.lat - deg_to_e7(HOME[0])) < 50 and abs(gp.alt - 488000) < 200

        # rates are simulation time: ATTITUDE at its default 10 Hz of sim time, then 50 Hz, then off
        def rate(mtype, wall=2.0):
            stamps = []
            end = time.monotonic() + wall
            while time.monotonic() < end:
                stamps += [m.time_boot_ms for m in link.poll(0.05)
                           if m.get_type() == mtype and m.get_srcComponent() == 1]
            assert len(stamps) > 5, (mtype, stamps)
            return (len(stamps) - 1) / ((stamps[-1] - stamps[0]) * 1e-3)
        assert 9.0 < rate("ATTITUDE") < 11.0
        link.command_long(R.MAV_CMD_SET_MESSAGE_INTERVAL, [R.MAVLINK_MSG_ID_ATTITUDE, 20000])
        assert 48.0 < rate("ATTITUDE") < 52.0
        mi = request(link, R.MAV_CMD_GET_MESSAGE_INTERVAL, [R.MAVLINK_MSG_ID_ATTITUDE], "MESSAGE_INTERVAL")
        assert (mi.message_id, mi.interval_us) == (R.MAVLINK_MSG_ID_ATTITUDE, 20000)
        link.command_long(R.MAV_CMD_SET_MESSAGE_INTERVAL, [R.MAVLINK_MSG_ID_ATTITUDE, -1])
        link.spin(0.3)
        assert link.wait_for("ATTITUDE", 1.0, raise_on_timeout=False) is None
        link.command_long(R.MAV_CMD_SET_MESSAGE_INTERVAL, [R.MAVLINK_MSG_ID_ATTITUDE, 0])   # default
        wait_msg(link, lambda m: m.get_type() == "ATTITUDE", 2, "ATTITUDE again")
        with pytest.raises(CommandDenied):
            link.command_long(R.MAV_CMD_SET_MESSAGE_INTERVAL, [R.MAVLINK_MSG_ID_HEARTBEAT, 1e5])
        with pytest.raises(CommandUnsupported):
            link.command_long(R.MAV_CMD_SET_MESSAGE_INTERVAL, [R.MAVLINK_MSG_ID_SCALED_IMU, 1e5])
        with pytest.raises(CommandUnsupported):
            link.command_long(R.MAV_CMD_REQUEST_MESSAGE, [R.MAVLINK_MSG_ID_SCALED_IMU])
        # HEARTBEAT stays 1 Hz of wall time even faster than real time
        t0 = time.monotonic()
        n0 = sum(1 for _ in [0])
        hbs = []
        link.add_listener(lambda m: hbs.append(time.monotonic()) if m.get_type() == "HEARTBEAT"
                          and m.get_srcComponent() == 1 else None)
        link.spin(3.2)
        assert 2 <= len(hbs) <= 4 and n0 == 1 and time.monotonic() - t0 >= 3.2
        # one sequence per link: no gaps from the autopilot on this link despite the 500 Hz
        # actuator stream on the simulator link
        assert link.stats.sources[(1, 1)]["received"] > 200
        assert link.stats.loss((1, 1)) < 0.01, link.stats.sources[(1, 1)]


# ---------------------------------------------------------------------------- commands
def test_every_command(vehicle):
    v = vehicle(speed=4.0, params={"MIS_TAKEOFF_ALT": 1.5})
    with v.link() as link:
        # refused commands carry the reason (STATUSTEXT, chunked if long)
        with pytest.raises(CommandDenied, match="not armed"):
            link.command_long(R.MAV_CMD_NAV_TAKEOFF, [NAN] * 7)
        with pytest.raises(CommandDenied, match="no mission"):
            link.command_long(R.MAV_CMD_MISSION_START, [0, 0])
        with pytest.raises(CommandUnsupported):
            link.command_long(31337, [])
        with pytest.raises(CommandDenied, match="failure injection off"):
            link.command_long(R.MAV_CMD_INJECT_FAILURE, [101, 1, 1])
        # arm, by COMMAND_INT to target component 0; takeoff with NaN = MIS_TAKEOFF_ALT
        link.command_int(R.MAV_CMD_COMPONENT_ARM_DISARM, [1], frame=0, target_component=0)
        wait_msg(link, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and is_armed(m), 3,
                 "armed")
        link.command_long(R.MAV_CMD_NAV_TAKEOFF, [NAN] * 7)
        wait_mode(link, "AUTO.TAKEOFF", 3)
        wait_alt(link, lambda h: h > 1.3, 20, "MIS_TAKEOFF_ALT")
        # retries with the same confirmation: one ACK each, run once
        raw = link.mav.command_long_encode(1, 1, R.MAV_CMD_DO_SET_MODE, 0, 1, 4, 3, NAN, NAN, NAN, NAN)
        acks = []
        link.add_listener(lambda m: acks.append(m.result) if m.get_type() == "COMMAND_ACK"
                          and m.command == R.MAV_CMD_DO_SET_MODE else None)
        t_dup = time.monotonic()
        for _ in range(3):
            link.send(raw)
            link.spin(0.15)
        assert acks == [R.MAV_RESULT_ACCEPTED] * 3
        link.spin(0.3)
        assert sum(1 for s in link.statustexts if s.time >= t_dup and s.text == "Mode: AUTO.LOITER") == 1
        with pytest.raises(CommandDenied, match="land first"):
            link.command_long(R.MAV_CMD_COMPONENT_ARM_DISARM, [0])
        with pytest.raises(CommandDenied):
            link.command_long(R.MAV_CMD_DO_SET_MODE, [1, 2, 0])                  # ALTCTL: not flown
        # DO_CHANGE_SPEED, DO_REPOSITION (COMMAND_INT, relative altitude), offboard setpoint
        link.command_long(R.MAV_CMD_DO_CHANGE_SPEED, [1, 0.8, -1])
        with pytest.raises(CommandDenied):
            link.command_long(R.MAV_CMD_DO_CHANGE_SPEED, [2, 0.5, -1])           # climb speed: no
        lat = HOME[0] + math.degrees(1.0 / 6371000.0)
        link.command_int(R.MAV_CMD_DO_REPOSITION, [-1, 0, 0, NAN], frame=R.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                         x=deg_to_e7(lat), y=deg_to_e7(HOME[1]), z=2.0)
        wait_mode(link, "AUTO.LOITER", 3)                                        # PX4: a reposition holds
        wait_msg(link, lambda m: m.get_type() == "LOCAL_POSITION_NED"
                 and math.dist((m.x, m.y, m.z), (1.0, 0.0, -2.0)) < 0.3, 20, "the reposition point")
        sp = link.mav.set_position_target_local_ned_encode(0, 1, 1, R.MAV_FRAME_LOCAL_NED, 0b110111111000,
                                                           0.0, 0.5, -2.0, 0, 0, 0, 0, 0, 0, 0, 0)
        end = time.monotonic() + 20                     # an offboard stream until the point

        def there():
            m = link.last.get("LOCAL_POSITION_NED")
            return m is not None and math.dist((m.x, m.y, m.z), (0.0, 0.5, -2.0)) < 0.3
        while not there():
            assert time.monotonic() < end, "never reached the setpoint"
            link.send(sp)
            link.spin(0.05)   # 20 Hz wall, 5 Hz of simulation time at 4x (COM_OF_LOSS_T 1 s sim)
        t_stop = time.monotonic()                       # the stream stops: PX4's offboard loss, Hold
        wait_text(link, lambda s: s.text == "Failsafe: offboard setpoints lost -> AUTO.LOITER", 10,
                  "offboard loss", since=t_stop)
        link.command_long(R.MAV_CMD_DO_SET_MODE, [129, 4, 3])                    # hold (base mode 129)
        wait_mode(link, "AUTO.LOITER", 3)
        # injection through the autopilot: forwarded to the plant only with SYS_FAILURE_EN = 1
        link.param_set("SYS_FAILURE_EN", 1)
        link.command_long(R.MAV_CMD_INJECT_FAILURE, [101, 4, 1, 0.95])
        assert link.param_get("SIM_ROT1_EFF", target_component=25).value == pytest.approx(0.95)
        link.command_long(R.MAV_CMD_INJECT_FAILURE, [101, 0, 1])
        assert link.param_get("SIM_ROT1_EFF", target_component=25).value == 1.0
        # RTL, then land; disarm on the ground
        link.command_long(R.MAV_CMD_NAV_RETURN_TO_LAUNCH, [])
        wait_mode(link, "AUTO.RTL", 3)
        link.command_long(R.MAV_CMD_NAV_LAND, [])
        wait_mode(link, "AUTO.LAND", 3)
        wait_msg(link, lambda m: m.get_type() == "EXTENDED_SYS_STATE"
                 and m.landed_state == R.MAV_LANDED_STATE_LANDING, 5, "landing state")
        wait_msg(link, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and not is_armed(m),
                 40, "disarmed after landing")
        link.command_long(R.MAV_CMD_COMPONENT_ARM_DISARM, [0])                   # already disarmed: fine
        assert link.stats.loss((1, 1)) < 0.01


def test_non_finite_set_mode_is_refused_and_the_autopilot_lives(vehicle):
    """Issue 14, defect 1: one DO_SET_MODE with NaN or inf in param 1-3 killed the process."""
    v = vehicle(speed=None)
    with v.link() as link:
        for p in ([NAN, 4, 4], [1, math.inf, 4], [1, 4, -math.inf]):
            with pytest.raises(CommandDenied, match="finite"):
                link.command_long(R.MAV_CMD_DO_SET_MODE, p)
            with pytest.raises(CommandDenied, match="finite"):
                link.command_int(R.MAV_CMD_DO_SET_MODE, p, frame=0)
        v.sitl.check()                                   # both children still running
        link.command_long(R.MAV_CMD_COMPONENT_ARM_DISARM, [1])
        wait_msg(link, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and is_armed(m), 3,
                 "armed after the probes")


# ---------------------------------------------------------------------------- missions
def _wp(seq, frame, cmd, x=0, y=0, z=0.0, p1=0.0, p2=0.0):
    return MissionItem(seq, frame, cmd, param1=p1, param2=p2, x=x, y=y, z=z)


def test_mission_protocol_bad_items_and_a_flight_to_the_end(vehicle):
    v = vehicle(speed=None)
    G, L, M = R.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, R.MAV_FRAME_LOCAL_NED, R.MAV_FRAME_MISSION
    lat1 = deg_to_e7(HOME[0] + math.degrees(1.5 / 6371000.0))
    mission = [
        _wp(0, G, R.MAV_CMD_NAV_TAKEOFF, 0, 0, 2.0),
        _wp(1, M, R.MAV_CMD_DO_CHANGE_SPEED, p1=1, p2=1.0),
        _wp(2, G, R.MAV_CMD_NAV_WAYPOINT, lat1, deg_to_e7(HOME[1]), 2.0),
        _wp(3, L, R.MAV_CMD_NAV_LOITER_TIME, 1.5, -1.0, -2.5, p1=1.0),          # NED: 1.5 N, 1 W, 2.5 up
        _wp(4, L, R.MAV_CMD_NAV_WAYPOINT, 0.0, 0.0, -2.0),
        _wp(5, M, R.MAV_CMD_NAV_LAND),
    ]
    with v.link() as link:
        link.mission_upload(mission)
        back = link.mission_download()
        assert [(i.command, i.frame) for i in back] == [(i.command, i.frame) for i in mission]
        assert back[3].x == pytest.approx(1.5) and back[3].y == pytest.approx(-1.0)

        def refused(items, result):
            with pytest.raises(MissionError) as e:
                link.mission_upload(items)
            assert e.value.outcome.mav_result == result, e.value
            assert len(link.mission_download()) == len(mission)        # the previous one is kept
        refused(mission[:2] + [_wp(2, M, 31000)], R.MAV_MISSION_UNSUPPORTED)
        refused([_wp(0, G, R.MAV_CMD_NAV_WAYPOINT, lat1, deg_to_e7(HOME[1]), 5000.0)],
                R.MAV_MISSION_INVALID_PARAM7)                                # unreachable altitude
        refused([_wp(0, L, R.MAV_CMD_NAV_WAYPOINT, 1.0, 1.0, 3.0)], R.MAV_MISSION_INVALID_PARAM7)  # underground
        refused([_wp(0, G, R.MAV_CMD_NAV_WAYPOINT, lat1, deg_to_e7(HOME[1]), NAN)], R.MAV_MISSION_INVALID_PARAM7)
        refused([_wp(0, G, R.MAV_CMD_NAV_WAYPOINT, 95 * 10**7, 0, 2.0)], R.MAV_MISSION_INVALID_PARAM5_X)
        refused([_wp(0, M, R.MAV_CMD_NAV_WAYPOINT, 0, 0, 2.0)], R.MAV_MISSION_UNSUPPORTED_FRAME)
        # a legacy MISSION_ITEM with a NaN latitude, sent by hand
        link.send(link.mav.mission_count_encode(1, 1, 1, 0))
        wait_msg(link, lambda m: m.get_type() == "MISSION_REQUEST_INT", 2, "the item request")
        link.send(link.mav.mission_item_encode(1, 1, 0, R.MAV_FRAME_GLOBAL_RELATIVE_ALT, 16, 0, 1, 0, 0, 0, 0,
                                               NAN, 8.5, 2.0, 0))
        ack = wait_msg(link, lambda m: m.get_type() == "MISSION_ACK", 2, "MISSION_ACK")
        assert ack.type == R.MAV_MISSION_INVALID_PARAM5_X
        assert len(link.mission_download()) == len(mission)

        # fly it: DO_SET_MODE AUTO.MISSION as MAVSDK does; MISSION_CURRENT and ITEM_REACHED follow
        reached, current = [], []
        link.add_listener(lambda m: reached.append(m.seq) if m.get_type() == "MISSION_ITEM_REACHED" else None)
        link.add_listener(lambda m: current.append((m.seq, m.total, m.mission_state))
                          if m.get_type() == "MISSION_CURRENT" and m.get_srcComponent() == 1 else None)
        link.command_long(R.MAV_CMD_COMPONENT_ARM_DISARM, [1])
        link.command_long(R.MAV_CMD_DO_SET_MODE, [1, 4, 4])
        wait_mode(link, "AUTO.MISSION", 3)
        end = time.monotonic() + 45
        while 5 not in reached and time.monotonic() < end:
            link.poll(0.05)
        assert reached == [0, 1, 2, 3, 4, 5], (reached, v.logs())
        assert any(c[1] == 6 and c[2] == R.MISSION_STATE_ACTIVE for c in current), current
        wait_msg(link, lambda m: m.get_type() == "MISSION_CURRENT" and m.get_srcComponent() == 1
                 and m.mission_state == R.MISSION_STATE_COMPLETE, 5, "MISSION_CURRENT COMPLETE")
        wait_msg(link, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and not is_armed(m),
                 20, "disarmed after the landing")
        link.mission_clear()
        assert link.mission_download() == []


# ---------------------------------------------------------------------------- parameters
def test_param_protocol_and_persistence(vehicle, tmp_path):
    pfile = tmp_path / "params.json"
    v = vehicle(speed=2.0, params_file=str(pfile))
    from autopilot.params import SPECS
    with v.link() as link:
        allp = link.param_list()
        assert [p.name for p in allp] == [s.name for s in SPECS]
        assert {p.count for p in allp} == {len(SPECS)} and [p.index for p in allp] == list(range(len(SPECS)))
        i = [s.name for s in SPECS].index("NAV_DLL_ACT")
        link.send(link.mav.param_request_read_encode(1, 1, b"", i))
        m = wait_msg(link, lambda m: m.get_type() == "PARAM_VALUE" and m.param_index == i, 2, "read by index")
        assert m.param_id == "NAV_DLL_ACT" and m.param_type == R.MAV_PARAM_TYPE_INT32
        assert struct.unpack("<i", struct.pack("<f", m.param_value))[0] == 0     # bytewise int
        assert link.param_set("NAV_DLL_ACT", 2).value == 2
        assert link.param_set("MIS_ACC_RAD", 0.4).value == pytest.approx(0.4)
        for bad in (NAN, 1e6, -1.0):
            with pytest.raises(ParamRejected) as e:
                link.param_set("MIS_ACC_RAD", bad)
            assert e.value.value.value == pytest.approx(0.4)                     # the old value echoed
        with pytest.raises(ParamRejected, match="outside"):
            link.param_set("NAV_DLL_ACT", 7)
        assert link.param_get("NAV_DLL_ACT").value == 2
    v.stop()
    v2 = vehicle(speed=2.0, params_file=str(pfile))
    with v2.link() as link:
        assert link.param_get("NAV_DLL_ACT").value == 2
        assert link.param_get("MIS_ACC_RAD").value == pytest.approx(0.4)


# ---------------------------------------------------------------------------- failsafes
def test_ground_station_link_loss_returns_home(vehicle):
    v = vehicle(speed=2.0, params={"NAV_DLL_ACT": 2, "COM_DL_LOSS_T": 1.5})
    with v.link() as link:
        take_off(link, 2.0)
        last_hb = link._next_hb - link.heartbeat_period
        link.heartbeat_period = None                    # the ground station goes quiet
        t0 = time.monotonic()
        wait_text(link, lambda s: s.text.startswith("Data link lost"), 5, "link lost", since=t0)
        assert time.monotonic() - last_hb >= 1.45
        wait_mode(link, "AUTO.RTL", 3)
        link.heartbeat_period = 1.0
        link._send_heartbeat(link.clock())
        wait_text(link, lambda s: s.text == "Data link regained", 3, "link regained", since=t0)
        wait_msg(link, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and not is_armed(m),
                 40, "landed at home")


def test_rotor_loss_lands_with_com_ft_act_2(vehicle):
    v = vehicle(speed=3.0, params={"COM_FT_ACT": 2, "SYS_FAILURE_EN": 1})
    with v.link() as link:
        take_off(link, 2.5)
        loe = {}
        link.add_listener(lambda m: loe.__setitem__(m.name, m.value) if m.get_type() == "NAMED_VALUE_FLOAT" else None)
        t0 = time.monotonic()
        link.command_long(R.MAV_CMD_INJECT_FAILURE, [101, 1, 2])
        fdd = wait_text(link, lambda s: s.text.startswith("FDD: rotor"), 10, "the FDD decision", since=t0)
        assert fdd.text.startswith("FDD: rotor 2 lost") and fdd.severity == R.MAV_SEVERITY_CRITICAL
        wait_text(link, lambda s: s.text.startswith("Controller switched to the fault-tolerant law")
                  and len(s.text) > 50, 3, "the switch (a chunked text)", since=t0)
        wait_mode(link, "AUTO.LAND", 3)
        hb = wait_msg(link, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 2, "heartbeat")
        assert hb.system_status in (R.MAV_STATE_CRITICAL, R.MAV_STATE_EMERGENCY)
        st = wait_msg(link, lambda m: m.get_type() == "SYS_STATUS", 3, "SYS_STATUS")
        assert not st.onboard_control_sensors_health & R.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        link.spin(0.5)
        assert loe.get("FDD_L2") == 1.0, loe                  # the latched decision
        wait_msg(link, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and not is_armed(m),
                 40, "landed on three rotors")
        assert not any("crashed" in s.text for s in link.statustexts), v.logs()


def test_plant_announces_a_crash(vehicle):
    v = vehicle(speed=None, params={"SYS_FAILURE_EN": 1})
    with v.link() as link:
        take_off(link, 2.5)
        t0 = time.monotonic()
        link.command_long(R.MAV_CMD_INJECT_FAILURE, [101, 1, 0])        # every rotor: it falls
        crash = wait_text(link, lambda s: s.compid == 25 and s.text.startswith("Plant: crashed"), 20,
                          "the plant's crash report", since=t0)
        assert crash.severity == R.MAV_SEVERITY_CRITICAL
        wait_msg(link, lambda m: m.get_type() == "NAMED_VALUE_INT" and m.name == "SIM_CRASH" and m.value == 1
                 and m.get_srcComponent() == 25, 3, "SIM_CRASH")
        wait_msg(link, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1
                 and m.system_status == R.MAV_STATE_EMERGENCY, 3, "the autopilot in EMERGENCY")
        wait_msg(link, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 25
                 and m.system_status == R.MAV_STATE_EMERGENCY, 3, "the plant in EMERGENCY")


# ---------------------------------------------------------------------------- instances
@pytest.mark.parametrize("module", ["autopilot.cli", "sitl_plant.cli"])
def test_instance_above_253_is_refused(module):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-m", module, "run", "--instance", "254"], capture_output=True,
                       text=True, timeout=60, env=env)
    assert r.returncode == 2, r.stderr
    assert "--instance 254: expected 0..253" in r.stderr and "Traceback" not in r.stderr
