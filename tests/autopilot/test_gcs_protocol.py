"""Ground-station services without sockets: STATUSTEXT chunks, telemetry builders (FDD latch,
quaternion, MISSION_CURRENT, home), the mission validator and new commands (the navigator's
failsafe: test_navigator.py)."""
import math
import os

import numpy as np
import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as R  # noqa: E402

from autopilot.flight.geofence import PositionLimits  # noqa: E402
from autopilot.flight.navigator import ItemKind, Mode, NavItem, Navigator  # noqa: E402
from autopilot.gcs import telemetry as tm  # noqa: E402
from autopilot.gcs.commands import REPLY, CommandHandler  # noqa: E402
from autopilot.gcs.mission_bridge import nav_item, validator  # noqa: E402
from autopilot.gcs.mission_server import StoredItem  # noqa: E402
from autopilot.params import ParamStore  # noqa: E402
from autopilot.vehicle import Autopilot  # noqa: E402

NAN = float("nan")
MAV = R.MAVLink(None, 1, 1)


def _roundtrip(msgs):
    parser = R.MAVLink(None)
    out = []
    for m in msgs:
        out += parser.parse_buffer(m.pack(MAV)) or []
    return out


def test_statustext_chunks():
    assert [m.id for m in tm.statustexts(MAV, 4, "short")] == [0]
    text = "x" * 49 + "y" * 60
    msgs = _roundtrip(tm.statustexts(MAV, 2, text))
    assert len({m.id for m in msgs}) == 1 and msgs[0].id != 0
    assert [m.chunk_seq for m in msgs] == [0, 1, 2]
    assert "".join(m.text for m in msgs) == text and len(msgs[-1].text) < 50
    exact = _roundtrip(tm.statustexts(MAV, 2, "z" * 100))     # fills its last chunk: an empty one follows
    assert [len(m.text) for m in exact] == [50, 50, 0]
    from groundstation.link import StatusTextAssembler
    asm = StatusTextAssembler()
    whole = [asm.add(m, (1, 1), 0.0) for m in msgs]
    assert whole[:-1] == [None, None] and whole[-1].text == text


def vehicle():
    ap = Autopilot(ParamStore())
    for _ in range(20):
        ap.step(np.zeros(16))
    return ap


def test_fdd_state_reports_the_latched_decision():
    ap = vehicle()
    ap.core.tel[:] = 0.0
    vals = {m.name: m.value for m in tm.fdd_state(MAV, 0, ap)}
    assert vals["FDD_L3"] == 0.0 and vals["FDD_LOST"] == 0
    from autopilot.core import S_LOST
    ap.core.st[S_LOST] = 3                      # the kernel's latched decision
    vals = {m.name: m.value for m in tm.fdd_state(MAV, 0, ap)}
    assert vals["FDD_L3"] == 1.0 and vals["FDD_LOST"] == 3 and vals["FDD_L1"] == 0.0


def test_quaternion_home_battery_version():
    q = tm.euler_to_quaternion(0.1, -0.2, 0.3)
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(2 * (w * y - z * x))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    assert (roll, pitch, yaw) == pytest.approx((0.1, -0.2, 0.3))
    (hp,) = _roundtrip([tm.home_position(MAV, (47.0, 8.0, 500.0))])
    assert (hp.latitude, hp.longitude, hp.altitude) == (470000000, 80000000, 500000)
    (gp,) = _roundtrip([tm.global_position_int(MAV, 0, np.zeros(16), (47.0, 8.0, 500.0))])
    assert (gp.lat, gp.lon, gp.alt, gp.relative_alt) == (470000000, 80000000, 500000, 0)
    (av,) = _roundtrip([tm.autopilot_version(MAV, 3)])
    assert av.capabilities & R.MAV_PROTOCOL_CAPABILITY_MAVLINK2 and av.uid == 3
    (bs,) = _roundtrip([tm.battery_status(MAV)])
    assert bs.battery_remaining == 100
    rpm = _roundtrip(tm.raw_rpm(MAV, np.r_[np.zeros(12), [100.0, 200.0, 300.0, 400.0]]))
    assert [m.index for m in rpm] == [0, 1, 2, 3]
    assert rpm[1].frequency == pytest.approx(200.0 * 60 / (2 * math.pi), rel=1e-6)


def test_mission_current_follows_the_navigator():
    nav = Navigator()
    assert tm.mission_current(MAV, nav).total == 0xFFFF
    nav.set_mission([NavItem(0, ItemKind.WAYPOINT, 0, 0, 2), NavItem(1, ItemKind.LAND)])
    m = tm.mission_current(MAV, nav)
    assert (m.seq, m.total, m.mission_state) == (0, 2, R.MISSION_STATE_NOT_STARTED)
    nav.armed = True
    nav.start_mission()
    assert tm.mission_current(MAV, nav).mission_state == R.MISSION_STATE_ACTIVE
    nav.mission_finished = True
    m = tm.mission_current(MAV, nav)
    assert (m.seq, m.mission_state) == (1, R.MISSION_STATE_COMPLETE)


def _item(cmd, frame, x=0, y=0, z=0.0, seq=0, **kw):
    return StoredItem(seq, frame, cmd, x=x, y=y, z=z, **kw)


def test_mission_validator_refuses_unreachable_altitudes():
    lim = validator(lambda: PositionLimits(alt_max=50.0), lambda: (47.0, 8.0, 500.0))

    def v(item):                  # the result alone; a refusal of a position says why
        res = lim(item)
        return res[0] if isinstance(res, tuple) else res
    G, L, M = R.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, R.MAV_FRAME_LOCAL_NED, R.MAV_FRAME_MISSION
    ok = R.MAV_MISSION_ACCEPTED
    assert v(_item(16, G, 470000100, 80000000, 10.0)) == ok
    assert lim(_item(16, G, 470000100, 80000000, 60.0)) == (R.MAV_MISSION_INVALID_PARAM7,
                                                            "height 60.0 m above home is over the 50 m limit")
    assert v(_item(16, L, 1.0, 1.0, 2.0)) == R.MAV_MISSION_INVALID_PARAM7          # NED z > 0: underground
    assert v(_item(16, R.MAV_FRAME_GLOBAL, 470000100, 80000000, 510.0)) == ok       # AMSL, 10 m above home
    assert v(_item(16, R.MAV_FRAME_GLOBAL, 470000100, 80000000, 490.0)) == R.MAV_MISSION_INVALID_PARAM7
    assert v(_item(22, G, 0, 0, 0.1)) == R.MAV_MISSION_INVALID_PARAM7               # takeoff too low
    # a waypoint at home level would fly into the ground; as item 0 it is a WPL file's home row
    # (MAVProxy's `wp load` sends it): home, not flown (ArduPilot's convention)
    res = lim(_item(16, R.MAV_FRAME_GLOBAL, 470000000, 80000000, 500.0, seq=1))
    assert res[0] == R.MAV_MISSION_INVALID_PARAM7 and "into the ground" in res[1]
    home_row = _item(16, R.MAV_FRAME_GLOBAL, 470000000, 80000000, 500.0, seq=0)
    assert lim(home_row) == ok
    assert nav_item(home_row, (47.0, 8.0, 500.0)).kind == ItemKind.SPEED
    assert v(_item(21, M)) == ok                                                     # land here
    assert v(_item(178, M, param1=1, param2=2.0)) == ok
    assert v(_item(31000, M)) == R.MAV_MISSION_UNSUPPORTED
    assert v(_item(16, G, 470000100, 80000000, NAN)) == R.MAV_MISSION_INVALID_PARAM7


def cmd(c, *p, src=(255, 190)):
    ps = list(p) + [NAN] * (7 - len(p))
    m = R.MAVLink_command_long_message(1, 1, c, 0, *ps)
    m._header = R.MAVLink_header(m.id, srcSystem=src[0], srcComponent=src[1])
    return m


def test_change_speed_mission_start_and_services():
    ap = vehicle()
    served = []
    h = CommandHandler(MAV, ap, ap.params, lambda: (0.0, 0.0, 0.0), sysid=1,
                       services={512: lambda m: served.append(m.param1) or (R.MAV_RESULT_ACCEPTED,
                                                                            [tm.autopilot_version(MAV, 1)])})
    out = h.handle(cmd(512, 148), "gcs", 0.0)
    assert [o.msg.get_type() for o in out] == ["COMMAND_ACK", "AUTOPILOT_VERSION"] and out[1].dest == REPLY
    h.handle(cmd(512, 148), "gcs", 0.1)                 # repeats are served again (not duplicates)
    assert served == [148, 148]
    ack = lambda o: [x.msg.result for x in o if x.msg.get_type() == "COMMAND_ACK"]  # noqa: E731
    assert ack(h.handle(cmd(178, 1, 1.2, -1), "gcs", 1.0)) == [R.MAV_RESULT_ACCEPTED]
    assert ap.nav.speed_xy == 1.2
    assert ack(h.handle(cmd(178, 1, -1, -1), "gcs", 1.1)) == [R.MAV_RESULT_ACCEPTED] and ap.nav.speed_xy == 1.2
    assert ack(h.handle(cmd(178, 1, -2, -1), "gcs", 1.2)) == [R.MAV_RESULT_ACCEPTED] and ap.nav.speed_xy == 0.0
    assert ack(h.handle(cmd(178, 2, 1.0, -1), "gcs", 1.3)) == [R.MAV_RESULT_DENIED]
    assert ack(h.handle(cmd(300, 0, 0), "gcs", 1.4)) == [R.MAV_RESULT_DENIED]           # no mission
    ap.set_mission([NavItem(0, ItemKind.WAYPOINT, 0, 0, 2), NavItem(1, ItemKind.WAYPOINT, 1, 0, 2)])
    assert ack(h.handle(cmd(400, 1), "gcs", 1.5)) == [R.MAV_RESULT_ACCEPTED]
    assert ack(h.handle(cmd(300, 1, 1), "gcs", 1.6)) == [R.MAV_RESULT_ACCEPTED]
    assert ap.mode == Mode.MISSION and ap.nav.current == 1
    long_denial = h.handle(cmd(22, NAN, NAN, NAN, NAN, NAN, NAN, 9999.0), "gcs", 2.0)
    texts = [o.msg for o in long_denial if o.msg.get_type() == "STATUSTEXT"]
    assert len(texts) >= 2 and texts[0].id != 0                                          # chunked reason


def test_reboot_is_refused_while_armed_unless_crashed():
    ap = vehicle()
    h = CommandHandler(MAV, ap, ap.params, lambda: (0.0, 0.0, 0.0), sysid=1)

    def result(*p):
        out = h.handle(cmd(R.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, *p), "gcs", 0.0)
        return [o.msg.result for o in out if o.msg.get_type() == "COMMAND_ACK"][0]
    ap.start_airborne(0.0, 0.0, 2.0)
    assert result(1, 0, 0, 0) == R.MAV_RESULT_DENIED and ap.armed
    ap.crashed = "the plant reports a crash"
    assert result(1, 0, 0, 0, 0, 0, 1) == R.MAV_RESULT_ACCEPTED and not ap.armed
    assert result(2, 0, 0, 0, 0, 0, 2) == R.MAV_RESULT_UNSUPPORTED          # shutdown: not in SITL
