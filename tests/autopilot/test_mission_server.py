"""Vehicle-side mission protocol, driven message by message (no ground station code).

Messages are packed by a GCS-side pymavlink instance and decoded again, so the
server sees exactly what it would get from a socket.
"""

from __future__ import annotations

import math
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.gcs.mission_server import (  # noqa: E402
    BROADCAST,
    MissionServer,
    ServerState,
    StoredItem,
    default_validate,
    item_from_message,
    item_to_message,
)

GCS = (255, 190)
OTHER_GCS = (254, 190)
LAT, LON = 473977420, 85455940


class Gcs:
    """Builds messages as a GCS with address ``src`` would send them."""

    def __init__(self, src=GCS):
        self.src = src
        self.mav = mavlink2.MAVLink(None, srcSystem=src[0], srcComponent=src[1])

    def wire(self, msg):
        return mavlink2.MAVLink(None).decode(bytearray(msg.pack(self.mav)))

    def count(self, n, mission_type=0, target=(1, 1)):
        return self.wire(mavlink2.MAVLink_mission_count_message(*target, n, mission_type))

    def item(self, seq, command=16, frame=6, x=LAT, y=LON, z=20.0, p=(0.0, 0.0, 0.0, 0.0), mission_type=0):
        return self.wire(
            mavlink2.MAVLink_mission_item_int_message(1, 1, seq, frame, command, 0, 1, *p, x, y, z, mission_type)
        )

    def legacy_item(self, seq, x_deg, y_deg, z=20.0, command=16, frame=3):
        return self.wire(mavlink2.MAVLink_mission_item_message(1, 1, seq, frame, command, 0, 1, 0, 0, 0, 0, x_deg, y_deg, z))

    def request_list(self, mission_type=0):
        return self.wire(mavlink2.MAVLink_mission_request_list_message(1, 1, mission_type))

    def request(self, seq, legacy=False):
        cls = mavlink2.MAVLink_mission_request_message if legacy else mavlink2.MAVLink_mission_request_int_message
        return self.wire(cls(1, 1, seq, 0))

    def ack(self, result=0, mission_type=0):
        return self.wire(mavlink2.MAVLink_mission_ack_message(1, 1, result, mission_type))

    def clear(self, mission_type=0):
        return self.wire(mavlink2.MAVLink_mission_clear_all_message(1, 1, mission_type))

    def set_current(self, seq):
        return self.wire(mavlink2.MAVLink_mission_set_current_message(1, 1, seq))


def _types(out):
    return [o.msg.get_type() for o in out]


def _only(out, mtype):
    (o,) = [o for o in out if o.msg.get_type() == mtype]
    return o


def _server(**kwargs):
    changes = []
    server = MissionServer(1, 1, on_mission_changed=changes.append, **kwargs)
    return server, changes


def _upload(server, gcs, items, now=0.0):
    """Upload raw item messages in order; returns everything the server sent."""
    sent = list(server.handle(gcs.count(len(items)), now))
    for msg in items:
        sent += server.handle(msg, now)
    return sent


def _square(gcs, n=7):
    return [gcs.item(i, z=10.0 + i) for i in range(n)]


# ---------------------------------------------------------------- upload


def test_a_refusal_with_a_reason_tells_the_uploader_why():
    """validate -> (result, why): the uploader gets the reason as STATUSTEXT (chunked when over
    50 bytes) before the MISSION_ACK; a plain result sends no text."""
    why = "height 50000.0 m above home is over the 120 m limit"
    server = MissionServer(1, 1, validate=lambda it: (mavlink2.MAV_MISSION_INVALID_PARAM7, why)
                           if it.seq == 1 else mavlink2.MAV_MISSION_ACCEPTED)
    gcs = Gcs()
    out = _upload(server, gcs, _square(gcs, 2))
    texts = [o for o in out if o.msg.get_type() == "STATUSTEXT"]
    assert texts and all(o.dest == GCS for o in texts)
    whole = b"".join(bytes(o.msg.text, "latin-1") if isinstance(o.msg.text, str) else o.msg.text for o in texts)
    assert whole.rstrip(b"\0").decode() == f"Mission item 1 rejected: {why}"
    acks = [o.msg.type for o in out if o.msg.get_type() == "MISSION_ACK"]
    assert acks == [mavlink2.MAV_MISSION_INVALID_PARAM7] and server.items == ()
    assert _types(out).index("MISSION_ACK") > _types(out).index("STATUSTEXT")


def test_upload_sequence_and_atomic_commit():
    server, changes = _server()
    gcs = Gcs()
    out = server.handle(gcs.count(3), 0.0)
    assert _types(out) == ["MISSION_REQUEST_INT"]
    assert (out[0].msg.seq, out[0].msg.mission_type, out[0].dest) == (0, 0, GCS)
    assert (out[0].msg.target_system, out[0].msg.target_component) == GCS
    assert server.state is ServerState.RECEIVING
    out = server.handle(gcs.item(0), 0.01)
    assert _types(out) == ["MISSION_REQUEST_INT"] and out[0].msg.seq == 1
    server.handle(gcs.item(1), 0.02)
    assert server.items == () and changes == []  # nothing replaced mid-upload
    out = server.handle(gcs.item(2, command=21, z=0.0), 0.03)
    ack = _only(out, "MISSION_ACK")
    assert ack.msg.type == mavlink2.MAV_MISSION_ACCEPTED and ack.dest == GCS
    current = _only(out, "MISSION_CURRENT")
    assert current.dest == BROADCAST and (current.msg.seq, current.msg.total) == (0, 3)
    assert current.msg.mission_state == mavlink2.MISSION_STATE_NOT_STARTED
    assert [i.seq for i in server.items] == [0, 1, 2] and server.items[2].command == 21
    assert server.items[0] == StoredItem(0, 6, 16, 0, 1, 0.0, 0.0, 0.0, 0.0, LAT, LON, 20.0, 0)
    assert changes == [server.items] and server.state is ServerState.IDLE


def test_out_of_order_item_is_dropped_and_expected_re_requested():
    server, _ = _server()
    gcs = Gcs()
    server.handle(gcs.count(3), 0.0)
    out = server.handle(gcs.item(2), 0.01)  # skipped ahead
    assert _types(out) == ["MISSION_REQUEST_INT"] and out[0].msg.seq == 0
    server.handle(gcs.item(0), 0.02)
    out = server.handle(gcs.item(5), 0.03)  # beyond count
    assert out[0].msg.seq == 1 and server.state is ServerState.RECEIVING
    server.handle(gcs.item(1), 0.04)
    out = server.handle(gcs.item(2), 0.05)
    assert _only(out, "MISSION_ACK").msg.type == mavlink2.MAV_MISSION_ACCEPTED
    assert len(server.items) == 3


def test_duplicate_item_is_ignored():
    server, changes = _server()
    gcs = Gcs()
    server.handle(gcs.count(3), 0.0)
    server.handle(gcs.item(0), 0.01)
    assert server.handle(gcs.item(0), 0.02) == []  # retry of an item we have
    server.handle(gcs.item(1), 0.03)
    server.handle(gcs.item(2), 0.04)
    assert len(server.items) == 3 and len(changes) == 1


def test_duplicate_last_item_gets_the_ack_again():
    server, changes = _server()
    gcs = Gcs()
    _upload(server, gcs, _square(gcs, 2))
    out = server.handle(gcs.item(1), 0.5)  # our ACK was lost, the GCS repeats
    assert _types(out) == ["MISSION_ACK"] and out[0].msg.type == mavlink2.MAV_MISSION_ACCEPTED
    assert len(changes) == 1
    out = server.handle(gcs.item(0), 0.6)  # a late duplicate of an earlier item: the same final ACK
    assert _types(out) == ["MISSION_ACK"] and out[0].msg.type == mavlink2.MAV_MISSION_ACCEPTED
    assert len(changes) == 1 and len(server.items) == 2
    out = server.handle(gcs.item(2), 0.65)  # not an item of that upload
    assert out[0].msg.type == mavlink2.MAV_MISSION_INVALID_SEQUENCE
    out = Gcs(OTHER_GCS).item(1)
    assert server.handle(out, 0.7)[0].msg.type == mavlink2.MAV_MISSION_INVALID_SEQUENCE


def test_duplicate_count_repeats_first_request():
    server, _ = _server()
    gcs = Gcs()
    server.handle(gcs.count(2), 0.0)
    out = server.handle(gcs.count(2), 0.1)
    assert _types(out) == ["MISSION_REQUEST_INT"] and out[0].msg.seq == 0
    server.handle(gcs.item(0), 0.2)
    out = server.handle(gcs.count(4), 0.3)  # a new upload restarts from 0
    assert out[0].msg.seq == 0
    out = _upload(server, gcs, _square(gcs, 4), 0.4)
    assert len(server.items) == 4


@pytest.mark.parametrize(
    "kwargs, result",
    [
        (dict(command=999), mavlink2.MAV_MISSION_UNSUPPORTED),
        (dict(command=mavlink2.MAV_CMD_DO_SET_SERVO), mavlink2.MAV_MISSION_UNSUPPORTED),
        (dict(frame=mavlink2.MAV_FRAME_LOCAL_ENU, x=100, y=100), mavlink2.MAV_MISSION_UNSUPPORTED_FRAME),
        (dict(frame=mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT), mavlink2.MAV_MISSION_UNSUPPORTED_FRAME),
        (dict(frame=mavlink2.MAV_FRAME_MISSION), mavlink2.MAV_MISSION_UNSUPPORTED_FRAME),
        (dict(x=900000001), mavlink2.MAV_MISSION_INVALID_PARAM5_X),
        (dict(y=-1800000001), mavlink2.MAV_MISSION_INVALID_PARAM6_Y),
        (dict(z=math.nan), mavlink2.MAV_MISSION_INVALID_PARAM7),
        (dict(command=22, z=math.inf), mavlink2.MAV_MISSION_INVALID_PARAM7),
    ],
)
def test_bad_item_refused_old_mission_kept(kwargs, result):
    server, changes = _server()
    gcs = Gcs()
    _upload(server, gcs, _square(gcs, 3))
    old = server.items
    server.handle(gcs.count(3), 1.0)
    server.handle(gcs.item(0), 1.01)
    out = server.handle(gcs.item(1, **kwargs), 1.02)
    assert _types(out) == ["MISSION_ACK"] and out[0].msg.type == result and out[0].dest == GCS
    assert server.items is old and len(changes) == 1 and server.state is ServerState.IDLE
    # the GCS may repeat the refused item: it gets the same answer
    assert server.handle(gcs.item(1, **kwargs), 1.1)[0].msg.type == result
    # and nothing of the aborted upload leaks into the next one
    _upload(server, gcs, _square(gcs, 2), 2.0)
    assert len(server.items) == 2


def test_nan_latitude_in_legacy_mission_item():
    server, changes = _server()
    gcs = Gcs()
    server.handle(gcs.count(2), 0.0)
    out = server.handle(gcs.legacy_item(0, math.nan, 8.5455940), 0.01)
    assert out[0].msg.type == mavlink2.MAV_MISSION_INVALID_PARAM5_X
    server.handle(gcs.count(2), 0.1)
    out = server.handle(gcs.legacy_item(0, 47.397742, math.nan), 0.11)
    assert out[0].msg.type == mavlink2.MAV_MISSION_INVALID_PARAM6_Y
    # a DO command with NaN x cannot be stored either (MISSION_ITEM_INT has no NaN)
    server.handle(gcs.count(1), 0.2)
    out = server.handle(gcs.legacy_item(0, math.nan, 0.0, command=178, frame=2), 0.21)
    assert out[0].msg.type == mavlink2.MAV_MISSION_INVALID_PARAM5_X
    assert server.items == () and changes == []


def test_legacy_mission_item_upload_converts_degrees():
    server, _ = _server()
    gcs = Gcs()
    out = _upload(server, gcs, [gcs.legacy_item(0, 47.397742, 8.545594), gcs.legacy_item(1, 47.4, 8.55, command=21)])
    assert _only(out, "MISSION_ACK").msg.type == mavlink2.MAV_MISSION_ACCEPTED
    item = server.items[0]
    assert isinstance(item.x, int) and abs(item.x - LAT) <= 40 and abs(item.y - LON) <= 10
    assert item.lat_deg == pytest.approx(47.397742, abs=1e-5)


def test_custom_validator_and_no_space():
    seen = []

    def validate(item):
        seen.append(item)
        return mavlink2.MAV_MISSION_DENIED if item.seq == 1 else mavlink2.MAV_MISSION_ACCEPTED

    server = MissionServer(1, 1, validate=validate, max_items=5)
    gcs = Gcs()
    out = _upload(server, gcs, _square(gcs, 3))
    acks = [o.msg.type for o in out if o.msg.get_type() == "MISSION_ACK"]
    # item 2, sent blindly after the refusal, finds no upload in progress
    assert acks == [mavlink2.MAV_MISSION_DENIED, mavlink2.MAV_MISSION_INVALID_SEQUENCE]
    assert [i.seq for i in seen] == [0, 1] and server.items == ()
    out = server.handle(gcs.count(6), 1.0)
    assert _types(out) == ["MISSION_ACK"] and out[0].msg.type == mavlink2.MAV_MISSION_NO_SPACE
    assert server.state is ServerState.IDLE


def test_request_retries_then_cancel():
    server, changes = _server()
    gcs = Gcs()
    server.handle(gcs.count(3), 0.0)
    server.handle(gcs.item(0), 0.0)
    assert server.tick(0.2) == []
    times = []
    t = 0.0
    out = []
    while t < 3.0 and server.state is ServerState.RECEIVING:
        t = round(t + 0.01, 6)
        for o in server.tick(t):
            times.append(t)
            out.append(o)
    assert _types(out) == ["MISSION_REQUEST_INT"] * 5 + ["MISSION_ACK"]
    assert all(o.msg.seq == 1 for o in out[:5])
    assert times == pytest.approx([0.25, 0.5, 0.75, 1.0, 1.25, 1.5])
    assert out[-1].msg.type == mavlink2.MAV_MISSION_OPERATION_CANCELLED and out[-1].dest == GCS
    assert server.items == () and changes == []


def test_retry_counter_resets_after_progress():
    server, _ = _server()
    gcs = Gcs()
    server.handle(gcs.count(2), 0.0)
    for k in range(1, 5):
        server.tick(0.25 * k)  # 4 retries for item 0
    server.handle(gcs.item(0), 1.1)
    for k in range(1, 6):
        out = server.tick(1.1 + 0.25 * k)  # 5 more retries for item 1, still alive
        assert _types(out) == ["MISSION_REQUEST_INT"]
    server.handle(gcs.item(1), 2.5)
    assert len(server.items) == 2


def test_other_gcs_denied_during_upload_and_gcs_cancel():
    server, _ = _server()
    gcs, other = Gcs(), Gcs(OTHER_GCS)
    _upload(server, gcs, _square(gcs, 2))
    old = server.items
    server.handle(gcs.count(3), 1.0)
    out = server.handle(other.count(2), 1.0)
    assert out[0].msg.type == mavlink2.MAV_MISSION_DENIED and out[0].dest == OTHER_GCS
    out = server.handle(other.clear(), 1.0)
    assert out[0].msg.type == mavlink2.MAV_MISSION_DENIED
    # a download by the other GCS is fine: it reads the old mission
    assert server.handle(other.request_list(), 1.0)[0].msg.count == 2
    server.handle(gcs.item(0), 1.1)
    assert server.handle(gcs.ack(mavlink2.MAV_MISSION_OPERATION_CANCELLED), 1.2) == []
    assert server.state is not ServerState.RECEIVING and server.items is old


def test_messages_for_others_are_ignored():
    server, _ = _server()
    gcs = Gcs()
    assert server.handle(gcs.count(2, target=(2, 1)), 0.0) == []
    assert server.handle(gcs.count(2, target=(1, 100)), 0.0) == []
    assert server.handle(gcs.wire(mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)), 0.0) == []
    assert _types(server.handle(gcs.count(2, target=(1, 0)), 0.0)) == ["MISSION_REQUEST_INT"]


# ---------------------------------------------------------------- download


def test_download():
    server, _ = _server()
    gcs = Gcs()
    _upload(server, gcs, _square(gcs, 3))
    out = server.handle(gcs.request_list(), 1.0)
    assert _types(out) == ["MISSION_COUNT"] and out[0].msg.count == 3 and out[0].dest == GCS
    assert server.state is ServerState.SENDING
    for seq in range(3):
        out = server.handle(gcs.request(seq), 1.0 + seq / 10)
        msg = out[0].msg
        assert msg.get_type() == "MISSION_ITEM_INT" and msg.seq == seq and msg.z == 10.0 + seq
        assert (msg.x, msg.y, msg.frame) == (LAT, LON, 6) and msg.current == (1 if seq == 0 else 0)
    assert server.handle(gcs.ack(), 1.5) == []
    assert server.state is ServerState.IDLE


def test_download_legacy_request_and_bad_seq():
    server, _ = _server()
    gcs = Gcs()
    _upload(server, gcs, _square(gcs, 2))
    server.handle(gcs.request_list(), 1.0)
    out = server.handle(gcs.request(1, legacy=True), 1.1)
    assert out[0].msg.get_type() == "MISSION_ITEM_INT" and out[0].msg.seq == 1
    out = server.handle(gcs.request(2), 1.2)
    assert _types(out) == ["MISSION_ACK"] and out[0].msg.type == mavlink2.MAV_MISSION_INVALID_SEQUENCE


def test_download_snapshot_is_not_mixed_with_a_new_upload():
    server, _ = _server()
    gcs, other = Gcs(), Gcs(OTHER_GCS)
    _upload(server, gcs, _square(gcs, 3))
    server.handle(other.request_list(), 1.0)
    server.handle(other.request(0), 1.0)
    _upload(server, gcs, [gcs.item(i, z=99.0) for i in range(2)], 1.1)
    assert len(server.items) == 2
    out = server.handle(other.request(2), 1.2)  # still the mission it listed
    assert out[0].msg.z == 12.0 and out[0].msg.current == 0
    server.handle(other.ack(), 1.3)
    assert server.handle(other.request(2), 1.4)[0].msg.type == mavlink2.MAV_MISSION_INVALID_SEQUENCE


def test_silent_downloader_is_forgotten():
    server, _ = _server()
    gcs = Gcs()
    _upload(server, gcs, _square(gcs, 2))
    server.handle(gcs.request_list(), 1.0)
    server.tick(5.9)
    assert server.state is ServerState.SENDING
    server.tick(6.1)
    assert server.state is ServerState.IDLE


def test_empty_mission_download():
    server, _ = _server()
    out = server.handle(Gcs().request_list(), 0.0)
    assert out[0].msg.count == 0 and server.state is ServerState.IDLE


# ---------------------------------------------------------------- clear, current, types


def test_clear_all():
    server, changes = _server()
    gcs = Gcs()
    _upload(server, gcs, _square(gcs, 2))
    out = server.handle(gcs.clear(), 1.0)
    assert _only(out, "MISSION_ACK").msg.type == mavlink2.MAV_MISSION_ACCEPTED
    assert _only(out, "MISSION_CURRENT").msg.total == 0xFFFF
    assert server.items == () and changes[-1] == ()
    out = server.handle(gcs.clear(), 1.1)  # repeated (lost ACK): same answer, no new change
    assert _types(out) == ["MISSION_ACK"] and len(changes) == 2
    out = server.handle(gcs.clear(mavlink2.MAV_MISSION_TYPE_ALL), 1.2)
    assert out[0].msg.type == mavlink2.MAV_MISSION_ACCEPTED and out[0].msg.mission_type == 255


def test_clear_cancels_own_upload():
    server, _ = _server()
    gcs = Gcs()
    server.handle(gcs.count(3), 0.0)
    server.handle(gcs.clear(), 0.1)
    assert server.state is ServerState.IDLE and server.tick(1.0) == []


def test_upload_of_zero_items_clears():
    server, changes = _server()
    gcs = Gcs()
    _upload(server, gcs, _square(gcs, 2))
    out = server.handle(gcs.count(0), 1.0)
    assert _only(out, "MISSION_ACK").msg.type == mavlink2.MAV_MISSION_ACCEPTED
    assert server.items == () and changes[-1] == ()


def test_set_current():
    seen = []
    server = MissionServer(1, 1, on_set_current=seen.append)
    gcs = Gcs()
    _upload(server, gcs, _square(gcs, 4))
    out = server.handle(gcs.set_current(2), 1.0)
    assert _types(out) == ["MISSION_CURRENT"] and out[0].dest == BROADCAST
    assert (out[0].msg.seq, out[0].msg.total) == (2, 4) and server.current_seq == 2 and seen == [2]
    server.handle(gcs.request_list(), 1.1)
    assert server.handle(gcs.request(2), 1.2)[0].msg.current == 1
    out = server.handle(gcs.set_current(9), 1.3)
    assert _types(out) == ["STATUSTEXT"] and out[0].dest == BROADCAST
    assert server.current_seq == 2 and seen == [2]
    assert server.set_current(3)[0].msg.seq == 3 and seen == [2, 3]


@pytest.mark.parametrize("mission_type", [mavlink2.MAV_MISSION_TYPE_FENCE, mavlink2.MAV_MISSION_TYPE_RALLY])
def test_fence_and_rally_unsupported(mission_type):
    server, _ = _server()
    gcs = Gcs()
    for msg in (gcs.count(2, mission_type), gcs.request_list(mission_type), gcs.clear(mission_type),
                gcs.item(0, mission_type=mission_type)):
        out = server.handle(msg, 0.0)
        assert _types(out) == ["MISSION_ACK"]
        assert out[0].msg.type == mavlink2.MAV_MISSION_UNSUPPORTED and out[0].msg.mission_type == mission_type
    assert server.state is ServerState.IDLE


def test_mission_current_message_without_mission():
    msg = MissionServer().mission_current_message()
    assert (msg.seq, msg.total, msg.mission_state) == (0, 0xFFFF, mavlink2.MISSION_STATE_NO_MISSION)


# ---------------------------------------------------------------- items


def test_item_conversions_local_frame():
    gcs = Gcs()
    msg = gcs.item(0, frame=mavlink2.MAV_FRAME_LOCAL_NED, x=125000, y=-35000, z=-10.0)
    item = item_from_message(msg)
    assert (item.x, item.y) == (12.5, -3.5)  # metres (MISSION_ITEM_INT carries m * 1e4)
    back = item_to_message(item, *GCS)
    assert (back.x, back.y, back.target_system) == (125000, -35000, 255)
    assert default_validate(item) == mavlink2.MAV_MISSION_ACCEPTED
    with pytest.raises(TypeError):
        item_from_message(gcs.wire(mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)))
    with pytest.raises(ValueError):
        StoredItem(0, mavlink2.MAV_FRAME_LOCAL_NED, 16).lat_deg
    assert StoredItem(0, 6, 16, x=LAT, y=LON).lon_deg == pytest.approx(8.545594)


def test_default_validate_accepts_the_supported_set():
    for command in (16, 19, 20, 21, 22, 178):
        for frame in (0, 1, 3, 5, 6):
            item = StoredItem(0, frame, command, x=LAT if frame != 1 else 5.0, y=LON if frame != 1 else 5.0)
            assert default_validate(item) == mavlink2.MAV_MISSION_ACCEPTED, (command, frame)
    assert default_validate(StoredItem(0, 2, 178, param2=5.0)) == mavlink2.MAV_MISSION_ACCEPTED
    assert default_validate(StoredItem(0, 2, 20)) == mavlink2.MAV_MISSION_ACCEPTED  # RTL: no position
    assert default_validate(StoredItem(0, 4, 16)) == mavlink2.MAV_MISSION_UNSUPPORTED_FRAME
