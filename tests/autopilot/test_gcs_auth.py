"""Who may talk to the vehicle (autopilot/gcs/auth.py): with a key every state-changing
message type is refused unsigned, with a wrong key and replayed, and accepted signed; the
GCS sysid gate; SETUP_SIGNING as PX4; the GCS the data-link failsafe serves."""
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from ftsitl.mavlink import mavlink2 as R  # noqa: E402
from ftsitl.mavlink.datagram import new_parser, parse_datagram  # noqa: E402
from ftsitl.mavlink.signing import passphrase_to_key, sign_outgoing  # noqa: E402

from autopilot.gcs.auth import CONTROL_TYPES, SYSID_REFUSED, Authority  # noqa: E402

KEY = passphrase_to_key("vehicle key")
NOW = 10**13
NAN = float("nan")

STATE_CHANGING = {   # one message of each type that changes the vehicle's state
    "COMMAND_LONG": lambda m: m.command_long_encode(1, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0),   # force disarm
    "COMMAND_INT": lambda m: m.command_int_encode(1, 1, 6, 192, 0, 0, -1, 0, 0, 0, 0, 0, 10.0),
    "PARAM_SET": lambda m: m.param_set_encode(1, 1, b"MPC_XY_VEL_MAX", 5.0, 9),
    "MISSION_COUNT": lambda m: m.mission_count_encode(1, 1, 0, 0),                           # clears it
    "MISSION_ITEM_INT": lambda m: m.mission_item_int_encode(1, 1, 0, 1, 16, 0, 1, 0, 0, 0, 0, 0, 0, -3.0, 0),
    "MISSION_ITEM": lambda m: m.mission_item_encode(1, 1, 0, 1, 16, 0, 1, 0, 0, 0, 0, 0, 0, -3.0, 0),
    "MISSION_CLEAR_ALL": lambda m: m.mission_clear_all_encode(1, 1, 0),
    "MISSION_SET_CURRENT": lambda m: m.mission_set_current_encode(1, 1, 2),
    "SET_POSITION_TARGET_LOCAL_NED": lambda m: m.set_position_target_local_ned_encode(
        0, 1, 1, 1, 0b110111111000, 0, 0, 50.0, 0, 0, 0, 0, 0, 0, 0, 0),                    # 50 m underground
    "SETUP_SIGNING": lambda m: m.setup_signing_encode(1, 1, [7] * 32, NOW),
}


def _frame(build, key=None, stamp=NOW, src=(255, 190)):
    tx = R.MAVLink(None, *src)
    if key is not None:
        sign_outgoing(tx, key, timestamp=stamp)
    (m,) = parse_datagram(new_parser(), bytes(build(tx).pack(tx)), dict(bad_datagrams=0, truncated=0,
                                                                        bad_frames=0))
    return m


def test_every_state_changing_type_is_refused_unsigned_wrongly_signed_and_replayed_and_accepted_signed():
    a = Authority(KEY, clock=lambda: NOW)
    assert set(STATE_CHANGING) <= CONTROL_TYPES | {"MISSION_ITEM"}
    for t, build in STATE_CHANGING.items():
        stamp = NOW + 100 * (1 + list(STATE_CHANGING).index(t))
        assert a.judge(_frame(build)).reason == "unsigned"
        assert not a.judge(_frame(build)).accepted
        wrong = a.judge(_frame(build, passphrase_to_key("guess"), stamp))
        assert (wrong.accepted, wrong.reason) == (False, "bad_signature")
        signed = _frame(build, KEY, stamp)
        assert signed.get_type() == t
        ok = a.judge(signed)
        assert ok.accepted and ok.signed
        replay = a.judge(signed)                                  # the same frame once more
        assert (replay.accepted, replay.reason) == (False, "replayed")
        for reason in ("unsigned", "bad_signature", "replayed"):
            assert a.refused_types[(t, reason)] >= 1, (t, reason)
    assert a.counts["accepted"] == len(STATE_CHANGING)


def test_the_allowlist_passes_unsigned_but_does_not_feed_the_failsafe_while_signing():
    a = Authority(KEY, clock=lambda: NOW)
    hb = _frame(lambda m: m.heartbeat_encode(R.MAV_TYPE_GCS, 8, 0, 0, 4))
    v = a.judge(hb)
    assert v.accepted and not v.signed and not a.serves(hb, v, "addr")
    signed_hb = _frame(lambda m: m.heartbeat_encode(R.MAV_TYPE_GCS, 8, 0, 0, 4), KEY, NOW + 1)
    v = a.judge(signed_hb)
    assert v.signed and a.serves(signed_hb, v, "addr")
    radio = _frame(lambda m: m.radio_status_encode(200, 190, 100, 50, 40, 0, 0))
    assert a.judge(radio).accepted


def test_the_gcs_sysid_gate():
    a = Authority(None, gcs_sysids=[0, 255, 0, 0])
    assert a.judge(_frame(STATE_CHANGING["PARAM_SET"])).accepted
    refused = a.judge(_frame(STATE_CHANGING["PARAM_SET"], src=(42, 1)))
    assert (refused.accepted, refused.reason) == (False, SYSID_REFUSED)
    hb = _frame(lambda m: m.heartbeat_encode(R.MAV_TYPE_GCS, 8, 0, 0, 4), src=(42, 1))
    v = a.judge(hb)
    assert v.accepted and not a.serves(hb, v, "x")         # seen, but not a GCS it serves
    a.set_gate([])
    assert a.open and a.judge(_frame(STATE_CHANGING["PARAM_SET"], src=(42, 1))).accepted


def test_an_open_vehicle_serves_the_operator_once_there_is_one():
    a = Authority()
    hb = lambda src: _frame(lambda m: m.heartbeat_encode(R.MAV_TYPE_GCS, 8, 0, 0, 4), src=src)  # noqa: E731
    stranger = hb((42, 1))
    assert a.serves(stranger, a.judge(stranger), "stranger")       # nobody commands yet: any GCS
    cmd = _frame(STATE_CHANGING["COMMAND_LONG"])
    a.judge(cmd)
    a.note_control(cmd, "gcs")            # a sender never heard as a GCS: not the operator
    assert a.operator is None and a.serves(stranger, a.judge(stranger), "stranger")
    mine = hb((255, 190))
    assert a.serves(mine, a.judge(mine), "gcs")                     # heard as a GCS: ...
    a.note_control(cmd, "gcs")                                      # ... now it is the operator
    assert not a.serves(stranger, a.judge(stranger), "stranger")
    assert a.serves(mine, a.judge(mine), "gcs") and not a.serves(mine, a.judge(mine), "elsewhere")
    quad = _frame(lambda m: m.heartbeat_encode(R.MAV_TYPE_QUADROTOR, 12, 0, 0, 4))
    assert not a.serves(quad, a.judge(quad), "gcs")


def test_setup_signing_as_px4():
    a = Authority(clock=lambda: NOW)
    m = _frame(STATE_CHANGING["SETUP_SIGNING"])
    assert a.setup_signing(m, armed=True)[0] is False and a.key is None     # never while armed
    applied, text, key = a.setup_signing(m, armed=False)                   # first key: unsigned is fine
    assert applied and key == bytes([7] * 32) and a.key == key and "key set" in text
    assert not a.judge(_frame(STATE_CHANGING["SETUP_SIGNING"])).accepted      # now it must be signed
    blank = _frame(lambda t: t.setup_signing_encode(1, 1, [0] * 32, 0), a.key, NOW)
    assert a.judge(blank).accepted
    applied, text, key = a.setup_signing(blank, armed=False)
    assert applied and key is None and a.key is None and "off" in text


@pytest.mark.parametrize("key", [None, KEY])
def test_messages_from_any_system_pass_an_open_or_keyed_vehicle_only_as_allowed(key):
    a = Authority(key, clock=lambda: NOW)
    cmd = _frame(STATE_CHANGING["COMMAND_LONG"], src=(42, 1))
    assert a.judge(cmd).accepted is (key is None)
