"""Ground-station side of the autopilot node, without sockets: commands, parameters,
telemetry encodings, mission items -> navigator items."""
import json
import math
import os
import struct

import numpy as np
import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.flight.navigator import ItemKind, Mode  # noqa: E402
from autopilot.gcs import telemetry as tm  # noqa: E402
from autopilot.gcs.commands import PLANT, REPLY, CommandHandler  # noqa: E402
from autopilot.gcs.mission_bridge import nav_items  # noqa: E402
from autopilot.gcs.mission_server import StoredItem  # noqa: E402
from autopilot.gcs.param_server import ParamServer  # noqa: E402
from autopilot.params import ParamStore  # noqa: E402
from autopilot.vehicle import Autopilot  # noqa: E402

NAN = float("nan")
R = mavlink2


def vehicle():
    ap = Autopilot(ParamStore())
    for _ in range(20):
        ap.step(np.zeros(16))
    mav = R.MAVLink(None, 1, 1)
    return ap, mav, CommandHandler(mav, ap, ap.params, lambda: (0.0, 0.0, 0.0), sysid=1, plant=(1, 25))


def cmd(c, *p, src=(255, 190), target=(1, 1)):
    ps = list(p) + [NAN] * (7 - len(p))
    m = R.MAVLink_command_long_message(target[0], target[1], c, 0, *ps)
    m._header = R.MAVLink_header(m.id, srcSystem=src[0], srcComponent=src[1])
    return m


def acks(out):
    return [o.msg.result for o in out if o.msg.get_type() == "COMMAND_ACK"]


def test_arm_takeoff_and_retries_are_idempotent():
    ap, mav, h = vehicle()
    assert acks(h.handle(cmd(400, 1), "gcs", 0.0)) == [R.MAV_RESULT_ACCEPTED]
    assert ap.armed
    assert acks(h.handle(cmd(22), "gcs", 0.1)) == [R.MAV_RESULT_ACCEPTED]   # all-NaN: default altitude
    assert ap.mode == Mode.TAKEOFF
    events_before = len(ap.nav._events)
    assert acks(h.handle(cmd(22), "gcs", 0.6)) == [R.MAV_RESULT_ACCEPTED]   # MAVSDK retry
    assert h.counts["duplicates"] == 1 and len(ap.nav._events) == events_before
    assert acks(h.handle(cmd(176, 1, 4, 3), "gcs", 1.0)) == [R.MAV_RESULT_ACCEPTED]
    assert ap.mode == Mode.HOLD
    assert acks(h.handle(cmd(176, 1, 4, 5), "gcs", 1.1)) == [R.MAV_RESULT_ACCEPTED]
    assert ap.mode == Mode.RTL
    assert acks(h.handle(cmd(176, 1, 2, 0), "gcs", 1.2)) == [R.MAV_RESULT_DENIED]   # ALTCTL: not flown
    assert acks(h.handle(cmd(176, 0, 4, 3), "gcs", 1.3)) == [R.MAV_RESULT_DENIED]   # no custom mode bit
    assert acks(h.handle(cmd(21), "gcs", 1.4)) == [R.MAV_RESULT_ACCEPTED]
    assert ap.mode == Mode.LAND


def test_denied_unsupported_and_not_ours():
    ap, mav, h = vehicle()
    out = h.handle(cmd(22), "gcs", 0.0)                  # not armed
    assert acks(out) == [R.MAV_RESULT_DENIED]
    assert any(o.msg.get_type() == "STATUSTEXT" and o.dest == REPLY for o in out)
    assert acks(h.handle(cmd(31337), "gcs", 0.1)) == [R.MAV_RESULT_UNSUPPORTED]
    assert h.is_ours(cmd(400, 1, target=(1, 0))) and h.is_ours(cmd(400, 1, target=(0, 0)))
    assert not h.is_ours(cmd(400, 1, target=(2, 1))) and not h.is_ours(cmd(400, 1, target=(1, 25)))


def test_failure_injection_needs_sys_failure_en_and_is_forwarded():
    ap, mav, h = vehicle()
    inj = cmd(420, 101, 1, 2)
    assert acks(h.handle(inj, "gcs", 0.0)) == [R.MAV_RESULT_DENIED]
    ap.params.set("SYS_FAILURE_EN", 1, save=False)
    inj2 = cmd(420, 101, 1, 3)
    out = h.handle(inj2, "gcs", 1.0)
    assert acks(out) == []                                # the plant answers
    (fwd,) = [o for o in out if o.dest == PLANT]
    assert (fwd.msg.target_system, fwd.msg.target_component, fwd.msg.param3) == (1, 25, 3.0)
    assert h.handle(inj2, "gcs", 1.2) == []               # retry while pending: not forwarded again
    plant_ack = R.MAVLink_command_ack_message(420, R.MAV_RESULT_ACCEPTED, 0, 0, 1, 1)
    (relay,) = h.on_plant_ack(plant_ack)
    assert relay.dest == "gcs" and relay.msg.result == R.MAV_RESULT_ACCEPTED and relay.msg.target_system == 255
    assert acks(h.handle(inj2, "gcs", 1.5)) == [R.MAV_RESULT_ACCEPTED]   # a late retry: same answer
    out = h.handle(cmd(420, 101, 1, 4), "gcs", 2.0)
    assert h.tick(2.5) == []
    (late,) = h.tick(3.1)                                 # no answer from the plant in 1 s
    assert late.msg.result == R.MAV_RESULT_FAILED and late.dest == "gcs"
    assert not ap.lost_rotor                              # the controller never saw any of it


def test_setpoint_and_reposition():
    ap, mav, h = vehicle()
    h.handle(cmd(400, 1), "gcs", 0.0)
    sp = R.MAVLink_set_position_target_local_ned_message(0, 1, 1, R.MAV_FRAME_LOCAL_NED, 0b110111111000,
                                                         1.0, 2.0, -3.0, 0, 0, 0, 0, 0, 0, 0, 0)
    h.handle_setpoint(sp)
    assert ap.mode == Mode.OFFBOARD and ap.nav.target == (1.0, -2.0, 3.0)
    ap.nav._setpoint_heard = False
    h.handle_setpoint(sp)                  # the same setpoint again: not re-applied, OFFBOARD goes on
    assert ap.nav._setpoint_heard and ap.mode == Mode.OFFBOARD
    rep = cmd(192, -1, 0, 0, NAN, NAN, NAN, 488.0 + 4.0)
    assert acks(h.handle(rep, "gcs", 1.0)) == [R.MAV_RESULT_ACCEPTED]
    assert ap.nav.target == (0.0, 0.0, 4.0) and ap.mode == Mode.HOLD     # PX4: a reposition holds there


def test_param_server_bytewise_ints():
    store = ParamStore()
    changed = []
    srv = ParamServer(R.MAVLink(None, 1, 1), store, lambda c: changed.extend(c.items()))
    lst = srv.handle(R.MAVLink_param_request_list_message(1, 1))
    assert len(lst) == len(store) and lst[-1].param_index == len(store) - 1
    (fe,) = [m for m in lst if m.param_id == "SYS_FAILURE_EN"]
    assert fe.param_type == R.MAV_PARAM_TYPE_INT32 and fe.param_index == store.index["SYS_FAILURE_EN"]
    one = struct.unpack("<f", struct.pack("<i", 1))[0]
    (v,) = srv.handle(R.MAVLink_param_set_message(1, 1, b"SYS_FAILURE_EN", one, R.MAV_PARAM_TYPE_INT32))
    assert store.get("SYS_FAILURE_EN") == 1 and changed == [("SYS_FAILURE_EN", 1.0)]
    assert struct.unpack("<i", struct.pack("<f", v.param_value))[0] == 1
    out = srv.handle(R.MAVLink_param_set_message(1, 1, b"MPC_XY_VEL_MAX", 1e6, R.MAV_PARAM_TYPE_REAL32))
    assert out[0].param_value == store.get("MPC_XY_VEL_MAX") and out[1].get_type() == "STATUSTEXT"
    assert srv.handle(R.MAVLink_param_set_message(1, 1, b"NOPE", 1.0, R.MAV_PARAM_TYPE_REAL32)) == []
    (r,) = srv.handle(R.MAVLink_param_request_read_message(1, 1, b"MDL_W_MAX", -1))
    assert r.param_value == 400.0


def test_heartbeat_modes_and_status():
    ap, mav, h = vehicle()
    hb = tm.heartbeat(mav, ap, True, False)
    assert hb.autopilot == R.MAV_AUTOPILOT_PX4 and hb.type == R.MAV_TYPE_QUADROTOR
    assert hb.custom_mode == (4 << 16) | (3 << 24) and hb.system_status == R.MAV_STATE_STANDBY
    assert not hb.base_mode & R.MAV_MODE_FLAG_SAFETY_ARMED and hb.base_mode & 1
    ap.arm()
    ap.takeoff(2.0)
    hb = tm.heartbeat(mav, ap, True, False)
    assert hb.custom_mode == (4 << 16) | (2 << 24) and hb.base_mode & R.MAV_MODE_FLAG_SAFETY_ARMED
    assert tm.heartbeat(mav, ap, True, True).system_status == R.MAV_STATE_EMERGENCY
    assert tm.heartbeat(mav, ap, False, False).system_status == R.MAV_STATE_BOOT
    assert tm.custom_mode(Mode.OFFBOARD) == 6 << 16
    s_ok = tm.sys_status(mav, ap, True)
    s_lost = tm.sys_status(mav, ap, False)
    assert s_ok.onboard_control_sensors_health & tm.SENSOR_BITS == tm.SENSOR_BITS
    assert s_lost.onboard_control_sensors_health & tm.SENSOR_BITS == 0
    assert s_ok.onboard_control_sensors_present == tm.PRESENT_BITS
    texts = tm.event_texts([("fdd", 2, 8.006), ("mode", Mode.LAND), ("unknown",)])
    assert texts[0] == (R.MAV_SEVERITY_CRITICAL, "FDD: rotor 2 lost, FT control from t=8.006s")
    assert texts[1][1] == "Mode: AUTO.LAND" and len(texts) == 2
    assert all(len(t.encode()) <= 50 for _, t in tm.event_texts([("fdd", 4, 12345.678)]))
    names = [m.name for m in tm.fdd_state(mav, 0, ap)]
    assert names == ["FDD_L1", "FDD_L2", "FDD_L3", "FDD_L4", "FDD_STAT", "FDD_LOSS", "FDD_LOSSC", "FDD_LOST",
                     "FDD_STATE", "FDD_CAND", "FDD_NREV"]


def test_mission_items_to_nav_items():
    items = [StoredItem(0, R.MAV_FRAME_MISSION, R.MAV_CMD_DO_CHANGE_SPEED, param1=1, param2=1.5),
             StoredItem(1, R.MAV_FRAME_LOCAL_NED, R.MAV_CMD_NAV_WAYPOINT, x=5.0, y=-0.0, z=-2.5),
             StoredItem(2, R.MAV_FRAME_LOCAL_NED, R.MAV_CMD_NAV_WAYPOINT, param1=3.0, x=5.0, y=-5.0, z=-2.5),
             StoredItem(3, R.MAV_FRAME_LOCAL_NED, R.MAV_CMD_NAV_LOITER_TIME, param1=2.0, x=0.0, y=0.0, z=-3.0),
             StoredItem(4, R.MAV_FRAME_MISSION, R.MAV_CMD_NAV_RETURN_TO_LAUNCH),
             StoredItem(5, R.MAV_FRAME_GLOBAL_RELATIVE_ALT, R.MAV_CMD_NAV_LAND, x=0, y=0, z=0.0),
             StoredItem(6, R.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, R.MAV_CMD_NAV_WAYPOINT,
                        x=int(round(47.397742e7)), y=int(round(8.545594e7)), z=2.0)]
    nav = nav_items(items)
    assert [n.kind for n in nav] == [ItemKind.SPEED, ItemKind.WAYPOINT, ItemKind.LOITER_TIME,
                                     ItemKind.LOITER_TIME, ItemKind.RTL, ItemKind.LAND, ItemKind.WAYPOINT]
    assert nav[0].value == 1.5 and (nav[1].x, nav[1].y, nav[1].z) == (5.0, 0.0, 2.5)
    assert math.copysign(1.0, nav[1].y) == 1.0
    assert (nav[2].y, nav[2].value) == (5.0, 3.0) and [n.seq for n in nav] == list(range(7))
    assert math.isnan(nav[5].x) and math.isnan(nav[5].y)
    np.testing.assert_allclose((nav[6].x, nav[6].y, nav[6].z), (0.0, 0.0, 2.0), atol=0.02)


def _cmd_int(c, p1, p2, p3, p4=NAN, x=0, y=0, z=NAN, src=(255, 190)):
    m = R.MAVLink_command_int_message(1, 1, R.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, c, 0, 0,
                                      p1, p2, p3, p4, x, y, z)
    m._header = R.MAVLink_header(m.id, srcSystem=src[0], srcComponent=src[1])
    return m


def test_non_finite_command_params_are_refused_and_never_raise():
    """Issue 14, defect 1: DO_SET_MODE with NaN / +-inf in p1-p3 raised out of the node loop.
    Every command, both message types, every param non-finite or huge: an ACK comes back and
    the handler keeps working."""
    ap, mav, h = vehicle()
    bad = (NAN, math.inf, -math.inf, 3.4e38, -3.4e38)
    for c in (400, 22, 21, 20, 176, 192, 178, 300, 420, 510, 511, 512, 520, 31000):
        for v in bad:
            for k in range(7):
                ps = [1.0, 4.0, 4.0, 0.0, 0.0, 0.0, 0.0]
                ps[k] = v
                out = h.handle(cmd(c, *ps, src=(255, 100 + k)), "gcs", 0.0)
                assert len(acks(out)) <= 1
            out = h.handle(_cmd_int(c, v, v, v), "gcs", 0.0)
            assert len(acks(out)) == 1
    for p in ((NAN, 4, 4), (1, NAN, 4), (1, 4, math.inf), (-math.inf, 4, 4)):
        out = h.handle(cmd(176, *p, src=(250, 1)), "gcs", 10.0)
        assert acks(out) == [R.MAV_RESULT_DENIED]
        assert any(o.msg.get_type() == "STATUSTEXT" for o in out)
        out = h.handle(_cmd_int(176, *p, src=(250, 2)), "gcs", 10.0)
        assert acks(out) == [R.MAV_RESULT_DENIED]
    assert acks(h.handle(cmd(176, 1, 4, 3, src=(250, 3)), "gcs", 20.0)) == [R.MAV_RESULT_ACCEPTED]


def test_a_handler_bug_answers_failed_and_the_handler_lives_on():
    ap, mav, h = vehicle()

    def broken():
        raise RuntimeError("boom")
    ap.land = broken
    out = h.handle(cmd(21), "gcs", 0.0)
    assert acks(out) == [R.MAV_RESULT_FAILED]
    assert "boom" in "".join(o.msg.text for o in out if o.msg.get_type() == "STATUSTEXT")
    h.services[512] = lambda m: 1 / 0
    assert acks(h.handle(cmd(512, 148), "gcs", 0.1)) == [R.MAV_RESULT_FAILED]
    assert acks(h.handle(cmd(400, 1), "gcs", 0.2)) == [R.MAV_RESULT_ACCEPTED] and ap.armed


def test_absurd_position_targets_are_denied_by_one_set_of_limits():
    """Issue 14, defect 4: DO_REPOSITION to longitude 214 deg, z = 3.4e38, a setpoint 50 m
    below the ground were flown."""
    ap, mav, h = vehicle()
    h.handle(cmd(400, 1), "gcs", 0.0)
    h.handle(cmd(22, NAN, NAN, NAN, NAN, NAN, NAN, 2.0), "gcs", 0.1)
    target = ap.nav.target

    def said(out):
        return "".join(o.msg.text for o in out if o.msg.get_type() == "STATUSTEXT")

    def denied(out, text):
        return acks(out) == [R.MAV_RESULT_DENIED] and text in said(out)
    assert denied(h.handle(cmd(192, -1, 0, 0, NAN, 47.4, 214.0, 500.0), "gcs", 1.0), "longitude 214")
    assert denied(h.handle(_cmd_int(192, -1, 0, 0, x=473977420, y=2140000000, z=5.0), "gcs", 1.1),
                  "longitude 214")
    assert denied(h.handle(_cmd_int(192, -1, 0, 0, z=3.4e38), "gcs", 1.2), "over the 100 m limit")
    assert denied(h.handle(cmd(22, NAN, NAN, NAN, NAN, NAN, NAN, 1e6), "gcs", 1.3), "over the 100 m")
    sp = R.MAVLink_set_position_target_local_ned_message(0, 1, 1, R.MAV_FRAME_LOCAL_NED, 0b110111111000,
                                                         0.0, 0.0, 50.0, 0, 0, 0, 0, 0, 0, 0, 0)
    out = h.handle_setpoint(sp)
    assert "under the ground" in said(out) and ap.mode != Mode.OFFBOARD
    assert ap.nav.target == target                           # nothing of it was flown
    ap.params.set("GF_MAX_HOR_DIST", 10.0, save=False)
    assert denied(h.handle(cmd(192, -1, 0, 0, NAN, 47.397742 + 0.001, 8.545594, NAN), "gcs", 2.0),
                  "beyond the 10 m geofence")                # 111 m north
    assert acks(h.handle(cmd(192, -1, 0, 0, NAN, 47.397742 + 0.00005, 8.545594, NAN), "gcs", 2.1)) == \
        [R.MAV_RESULT_ACCEPTED]                              # 5.6 m north: inside


def test_param_set_bursts_are_saved_and_applied_together_and_answered_once_saved(tmp_path):
    """Issue 14, defect 6: each PARAM_SET saved (fsync) and refreshed the gains on its own."""
    store = ParamStore(path=tmp_path / "p.json")
    commits = []
    srv = ParamServer(R.MAVLink(None, 1, 1), store, lambda c: commits.append(dict(c)), commit_interval_s=0.1)

    def set_(value, now, who):
        m = R.MAVLink_param_set_message(1, 1, b"MPC_XY_VEL_MAX", value, R.MAV_PARAM_TYPE_REAL32)
        return srv.handle(m, now, who)
    (first,) = set_(2.5, 0.0, "a")                      # quiet: saved, applied and answered at once
    assert first.param_value == 2.5 and commits == [{"MPC_XY_VEL_MAX": 2.5}]
    assert json.loads((tmp_path / "p.json").read_text())["MPC_XY_VEL_MAX"] == 2.5
    assert [set_(3.0 + 0.1 * i, 0.001 * i, "b") for i in range(1, 50)] == [[]] * 49   # a burst: held
    assert srv.tick(0.05) == [] and len(commits) == 1
    assert json.loads((tmp_path / "p.json").read_text())["MPC_XY_VEL_MAX"] == 2.5     # not saved yet
    answers = srv.tick(0.1)                              # one save and one refresh for the burst
    last = store.get("MPC_XY_VEL_MAX")
    assert last == pytest.approx(7.9) and commits[1:] == [{"MPC_XY_VEL_MAX": last}]
    assert len(answers) == 49 and {who for who, _ in answers} == {"b"}
    assert all(m.param_value == pytest.approx(last) for _, m in answers)
    assert json.loads((tmp_path / "p.json").read_text())["MPC_XY_VEL_MAX"] == last
    (same,) = set_(store.get("MPC_XY_VEL_MAX"), 0.15, "a")   # no change: answered, nothing saved
    assert same.param_value == store.get("MPC_XY_VEL_MAX") and len(commits) == 2 and srv.commits == 2


class SlowSaver:
    """The node's background saver, done when the test says so (``saved``)."""

    def __init__(self):
        self.requested = self.saved = 0

    def request(self):
        self.requested += 1
        return self.requested


def test_answers_wait_for_the_save_that_holds_them():
    saver = SlowSaver()
    store = ParamStore()
    srv = ParamServer(R.MAVLink(None, 1, 1), store, None, commit_interval_s=0.1, saver=saver)
    m = R.MAVLink_param_set_message(1, 1, b"MIS_ACC_RAD", 0.5, R.MAV_PARAM_TYPE_REAL32)
    assert srv.handle(m, 0.0, "a") == [] and store.get("MIS_ACC_RAD") == 0.5    # applied, not answered
    assert srv.tick(0.01) == []
    saver.saved = 1
    (answer,) = srv.tick(0.02)
    assert answer[0] == "a" and answer[1].param_value == 0.5 and srv.tick(0.03) == []


def test_an_answer_carries_the_value_its_save_holds_and_a_repeat_waits_for_that_save():
    saver = SlowSaver()
    store = ParamStore()
    srv = ParamServer(R.MAVLink(None, 1, 1), store, None, commit_interval_s=0.1, saver=saver)

    def set_(value, now, who):
        return srv.handle(R.MAVLink_param_set_message(1, 1, b"MIS_ACC_RAD", value, R.MAV_PARAM_TYPE_REAL32),
                          now, who)
    assert set_(0.5, 0.0, "a") == []               # save 1 holds 0.5
    assert set_(0.5, 0.01, "b") == []              # the same value again: waits for save 1 too
    assert set_(0.6, 0.02, "c") == []              # held for the next commit
    assert srv.tick(0.05) == []
    saver.saved = 1
    answers = srv.tick(0.06)
    assert sorted((who, round(m.param_value, 3)) for who, m in answers) == [("a", 0.5), ("b", 0.5)]
    assert srv.tick(0.11) == [] and saver.requested == 2          # 0.6 committed: save 2
    saver.saved = 2
    ((who, m),) = srv.tick(0.12)
    assert who == "c" and round(m.param_value, 3) == 0.6
    assert [round(m.param_value, 3) for m in set_(0.6, 0.13, "d")] == [0.6]   # saved: answered at once


def test_a_few_commits_come_at_once_a_flood_of_them_is_spaced_to_its_share_of_time():
    from autopilot.gcs.param_server import COMMIT_BURST_S, COMMIT_SHARE
    store = ParamStore()
    took = 0.1                                     # each commit: 100 ms of gain refresh
    clock = [0.0]
    commits = []                                   # when each commit came
    srv = ParamServer(R.MAVLink(None, 1, 1), store, lambda changed: commits.append(clock[0]) or took,
                      commit_interval_s=0.1)
    answered = 0
    while clock[0] < 60.0:                         # a new value every 10 ms for a minute
        t = clock[0]
        m = R.MAVLink_param_set_message(1, 1, b"MIS_ACC_RAD", 0.3 + (t % 1.0) * 0.1, R.MAV_PARAM_TYPE_REAL32)
        answered += len(srv.handle(m, t, "a")) + len(srv.tick(t))
        clock[0] = round(t + 0.01, 2)
    burst = int(COMMIT_BURST_S / took) + 1
    gaps = [round(b - a, 2) for a, b in zip(commits, commits[1:])]
    assert all(g <= 0.11 for g in gaps[:burst - 1])                   # the credit: every interval
    assert min(gaps[burst:]) >= took / COMMIT_SHARE - 0.01            # then spaced to 2 % of the time
    assert len(commits) * took <= COMMIT_BURST_S + took + COMMIT_SHARE * 60.0 and answered >= len(commits)
