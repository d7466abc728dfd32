"""MAVLink 2 signing against the real processes (issue 14, defects 2 and 3): with a key set by
``groundstation signing setup``, each state-changing message type sent from another socket is
refused unsigned, with a wrong key and replayed, and accepted signed; the plant's own port
and the routing to it obey the same key; the refusals are counted per type and reason."""
from __future__ import annotations

import json
import math
import socket
import time

import pytest

from ftsitl.mavlink import mavlink2 as R
from ftsitl.mavlink.mission import MissionItem
from ftsitl.mavlink.ports import PLANT_COMPID
from ftsitl.mavlink.signing import passphrase_to_key, sign_outgoing, signing_timestamp
from groundstation import signing
from groundstation.link import Link, is_armed

PASSPHRASE = "flight-key"
KEY = passphrase_to_key(PASSPHRASE)
WRONG = passphrase_to_key("a-guess")
SETTLE_S = 0.4        # long enough for the vehicle to have acted on a datagram it accepted
REAL32 = R.MAV_PARAM_TYPE_REAL32
MISSION = [MissionItem(i, R.MAV_FRAME_LOCAL_NED, R.MAV_CMD_NAV_WAYPOINT, x=float(i), y=0.0, z=-2.0)
           for i in range(3)]


class Sender:
    """Another ground station's socket: the same frame unsigned, with a wrong key, signed, and
    the signed bytes once more (a replay)."""

    def __init__(self, addr):
        self.addr = addr
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.plain = R.MAVLink(None, 255, 190)
        self.wrong = R.MAVLink(None, 255, 190)
        sign_outgoing(self.wrong, WRONG, link_id=7)
        self.right = R.MAVLink(None, 255, 190)
        sign_outgoing(self.right, KEY, link_id=7)
        self.last = None

    def send(self, build, how, to=None):
        to = to or self.addr
        if how == "replayed":
            buf = self.last
        else:
            mav = {"unsigned": self.plain, "bad_signature": self.wrong, "signed": self.right}[how]
            buf = bytes(build(mav).pack(mav))
            mav.seq = (mav.seq + 1) & 0xFF
            if how == "signed":
                self.last = buf
        self.sock.sendto(buf, to)

    def close(self):
        self.sock.close()


def _spin(link, s=SETTLE_S):
    link.spin(s)


def _fresh(link, name, msg_id):
    """The vehicle's ``name`` message as it is now: asked for with MAV_CMD_REQUEST_MESSAGE on
    the (signed) ground-station link, which the autopilot handles after every datagram sent
    to it before (one socket, in order); None if none came within 2 s."""
    got = []
    listener = link.add_listener(lambda m: m.get_type() == name and got.append(m))
    try:
        link.command_long(R.MAV_CMD_REQUEST_MESSAGE, [msg_id])
        end = link.clock() + 2.0
        while not got and link.clock() < end:
            link.poll(0.02)
    finally:
        link.remove_listener(listener)
    return got[-1] if got else None


def _armed(link):
    hb = _fresh(link, "HEARTBEAT", R.MAVLINK_MSG_ID_HEARTBEAT)
    return hb is not None and is_armed(hb)


def _until(effect, timeout=5.0):
    """Whether ``effect()`` became true within ``timeout`` s (asked every 0.05 s)."""
    end = time.monotonic() + timeout
    while True:
        if effect():
            return True
        if time.monotonic() >= end:
            return False
        time.sleep(0.05)


def _counters(path, key):
    for line in reversed(path.read_text().splitlines()):
        if line.startswith("{") and key in line:
            return json.loads(line)[key]
    raise AssertionError(f"no {key} in {path}")


def test_each_state_changing_message_is_refused_unless_signed_with_the_key(link_factory):
    ln = link_factory()                  # its parameter file holds the key
    ln.start_plant()
    ln.start_autopilot()
    ln.wait_sensors()
    gcs = ln.gcs
    assert signing.setup(gcs, PASSPHRASE) == "Signing: key set"
    s = Sender(ln.autopilot_addr)
    checked = []

    def each_way(name, build, effect, undo, to=None):
        """unsigned and with a wrong key: no effect once the vehicle had SETTLE_S to act; signed:
        the effect (waited for); undone; the signed bytes replayed: no effect."""
        s.send(build, "unsigned", to)
        s.send(build, "bad_signature", to)
        _spin(gcs)
        assert not effect(), (name, "unsigned or bad_signature")
        s.send(build, "signed", to)
        assert _until(effect), (name, "signed")
        _spin(gcs)       # what the signed message sent back to every peer (a PARAM_VALUE echo) is in
        undo()           # before the undo, whose own echo it would otherwise be taken for
        assert not effect(), (name, "undone")
        s.send(build, "replayed", to)
        _spin(gcs)
        assert not effect(), (name, "replayed")
        checked.append(name)

    try:
        speed = lambda: abs(gcs.param_get("MPC_XY_VEL_MAX").value - 5.0) < 1e-6  # noqa: E731
        each_way("PARAM_SET", lambda m: m.param_set_encode(1, 1, b"MPC_XY_VEL_MAX", 5.0, REAL32), speed,
                 lambda: gcs.param_set("MPC_XY_VEL_MAX", 2.0, param_type=REAL32))

        # a new key must be signed with the current one; the replay of that change is refused
        other = passphrase_to_key("another")
        rotated = []

        def rotated_now():
            return bool(rotated) and rotated.pop()

        def try_other_key():
            probe = Link(f"udpout:{ln.autopilot_addr[0]}:{ln.autopilot_addr[1]}", heartbeat_hz=0,
                         target_system=1, signing_key=other)
            try:
                probe.param_get("MIS_ACC_RAD", tries=2, timeout=0.3)
                rotated.append(True)
            except Exception:
                rotated.append(False)
            finally:
                probe.close()
            return rotated_now()

        def back_to_key():
            gcs.set_signing_key(other)
            assert signing.setup(gcs, PASSPHRASE) == "Signing: key set"    # signed with "another"
        each_way("SETUP_SIGNING", lambda m: m.setup_signing_encode(1, 1, list(other), signing_timestamp()),
                 try_other_key, back_to_key)

        gcs.mission_upload(MISSION)
        count = lambda: len(gcs.mission_download()) == 0  # noqa: E731
        each_way("MISSION_CLEAR_ALL", lambda m: m.mission_clear_all_encode(1, 1, 0), count,
                 lambda: gcs.mission_upload(MISSION))
        each_way("MISSION_COUNT", lambda m: m.mission_count_encode(1, 1, 0, 0), count,
                 lambda: gcs.mission_upload(MISSION))

        def at_item_2():
            current = _fresh(gcs, "MISSION_CURRENT", R.MAVLINK_MSG_ID_MISSION_CURRENT)
            return current is not None and current.seq == 2

        def item_0():
            gcs.send(gcs.mav.mission_set_current_encode(1, 1, 0))
            _spin(gcs)
        each_way("MISSION_SET_CURRENT", lambda m: m.mission_set_current_encode(1, 1, 2), at_item_2, item_0)

        # the plant, through the autopilot and at its own port
        def wind(name):
            return lambda: abs(ln.plant_param(name, via_autopilot=True).value - 0.5) < 1e-6

        def calm(name):
            return lambda: gcs.param_set(name, 0.0, target_component=PLANT_COMPID, param_type=REAL32)
        each_way("PARAM_SET to the plant", lambda m: m.param_set_encode(1, PLANT_COMPID, b"SIM_WIND_FX", 0.5,
                                                                         REAL32), wind("SIM_WIND_FX"),
                 calm("SIM_WIND_FX"))
        each_way("PARAM_SET at the plant's port",
                 lambda m: m.param_set_encode(1, PLANT_COMPID, b"SIM_WIND_FY", 0.5, REAL32), wind("SIM_WIND_FY"),
                 calm("SIM_WIND_FY"), to=ln.plant_addr)
        eff = lambda: ln.plant_param("SIM_ROT2_EFF", via_autopilot=True).value == 0.0  # noqa: E731
        restore = lambda: s.sock.sendto(bytes(s.right.command_long_encode(  # noqa: E731
            1, PLANT_COMPID, 420, 0, 101, 0, 2, 0, 0, 0, 0).pack(s.right)), ln.plant_addr)
        each_way("INJECT_FAILURE at the plant's port", lambda m: m.command_long_encode(
            1, PLANT_COMPID, 420, 0, 101, 1, 2, 0, 0, 0, 0), eff, lambda: (restore(), _spin(gcs)),
            to=ln.plant_addr)
        armed = lambda: _armed(gcs)  # noqa: E731
        disarm = lambda: gcs.command_long(R.MAV_CMD_COMPONENT_ARM_DISARM, [0])  # noqa: E731
        each_way("COMMAND_LONG", lambda m: m.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
                 armed, disarm)
        each_way("COMMAND_INT", lambda m: m.command_int_encode(1, 1, 0, 400, 0, 0, 1, 0, 0, 0, 0, 0, 0.0),
                 armed, disarm)

        gcs.command_long(R.MAV_CMD_COMPONENT_ARM_DISARM, [1])
        def mode_offboard_texts():
            return sum(1 for st in gcs.statustexts if st.text == "Mode: OFFBOARD")
        switches = [mode_offboard_texts()]

        def offboard():                  # a switch to OFFBOARD since the last look (one setpoint only:
            _spin(gcs, 0.1)              # after COM_OF_LOSS_T the vehicle holds again, as PX4)
            switches.append(mode_offboard_texts())
            return switches[-1] > switches[-2]
        hold = lambda: gcs.command_long(R.MAV_CMD_DO_SET_MODE, [1, 4, 3])  # noqa: E731
        each_way("SET_POSITION_TARGET_LOCAL_NED", lambda m: m.set_position_target_local_ned_encode(
            0, 1, 1, R.MAV_FRAME_LOCAL_NED, 0b110111111000, 0.0, 0.0, -1.0, 0, 0, 0, 0, 0, 0, 0, 0),
            offboard, hold)

        assert math.isfinite(gcs.param_get("MPC_XY_VEL_MAX").value)
    finally:
        s.close()
        ln.stop()
    ap = _counters(ln.tmp / "autopilot.log", "autopilot_stats")
    refused = ap["auth_refused_types"]
    for t in ("PARAM_SET", "SETUP_SIGNING", "MISSION_CLEAR_ALL", "MISSION_COUNT", "MISSION_SET_CURRENT",
              "COMMAND_LONG", "COMMAND_INT", "SET_POSITION_TARGET_LOCAL_NED"):
        for reason in ("unsigned", "bad_signature", "replayed"):
            assert refused.get(f"{t}:{reason}", 0) >= 1, (t, reason, refused)
    plant = _counters(ln.tmp / "plant.log", "plant_stats")
    for reason in ("unsigned", "bad_signature", "replayed"):
        assert plant.get(f"refused_{reason}", 0) >= 2, (reason, plant)
    assert len(checked) == 11 and ap["signing"]


@pytest.mark.parametrize("sysid, accepted", [(255, True), (42, False)])
def test_the_gcs_sysid_gate(link_factory, sysid, accepted):
    ln = link_factory(autopilot_args=["--param", "MAV_GCS_SYSID1=255"])
    ln.start_plant()
    ln.start_autopilot()
    ln.wait_sensors()
    other = Link(f"udpout:{ln.autopilot_addr[0]}:{ln.autopilot_addr[1]}", heartbeat_hz=0, target_system=1,
                 source_system=sysid)
    try:
        res = other.command_long(R.MAV_CMD_COMPONENT_ARM_DISARM, [1], tries=2, timeout=0.4, check=False)
        assert (res.result == R.MAV_RESULT_ACCEPTED) is accepted and (res.result is None) is not accepted
    finally:
        other.close()
