"""GCS mission client against the vehicle's MissionServer, wired in memory.

Every message is really packed by its sender's MAVLink instance and decoded by a
parser on the other side (so float32 rounding, addressing and the header's sysid are
exercised). Time is simulated; nothing sleeps and no socket is opened.
"""

from __future__ import annotations

import math
import os
from collections import deque
from dataclasses import astuple, replace

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.gcs.mission_server import MissionServer, ServerState  # noqa: E402
from groundstation.mission import MissionItem, square_mission  # noqa: E402
from groundstation.mission.client import (  # noqa: E402
    MissionBusyError,
    MissionClient,
    MissionResult,
    Operation,
)

HOME_LAT, HOME_LON = 47.397742, 8.545594
GCS = (255, mavlink2.MAV_COMP_ID_MISSIONPLANNER)
VEHICLE = (1, 1)


class Net:
    """A zero-latency link between one client and one server, with a drop filter.

    ``drop(direction, msg)`` is called for each message ("up" = GCS -> vehicle,
    "down" = vehicle -> GCS) and returns True to lose it.
    """

    def __init__(self, server: MissionServer, client: MissionClient, drop=None):
        self.server, self.client = server, client
        self.drop = drop or (lambda direction, msg: False)
        self.gcs_mav = mavlink2.MAVLink(None, srcSystem=GCS[0], srcComponent=GCS[1])
        self.veh_mav = mavlink2.MAVLink(None, srcSystem=VEHICLE[0], srcComponent=VEHICLE[1])
        self.up: deque = deque()
        self.down: deque = deque()
        self.log: list[tuple[float, str, str]] = []
        self.now = 0.0

    def _wire(self, msg, mav):
        return mavlink2.MAVLink(None).decode(bytearray(msg.pack(mav)))

    def deliver(self) -> None:
        while self.up or self.down:
            while self.up:
                out = self.up.popleft()
                self.log.append((self.now, "up", out.msg.get_type()))
                if self.drop("up", out.msg):
                    continue
                self.down.extend(self.server.handle(self._wire(out.msg, self.gcs_mav), self.now))
            while self.down:
                out = self.down.popleft()
                self.log.append((self.now, "down", out.msg.get_type()))
                if self.drop("down", out.msg):
                    continue
                if out.dest not in (GCS, (0, 0)):
                    continue
                self.up.extend(self.client.handle(self._wire(out.msg, self.veh_mav), self.now))

    def run(self, first, *, dt=0.01, limit_s=30.0):
        """Send ``first`` (the start_* result), then run until the client is idle."""
        self.up.extend(first)
        self.deliver()
        while self.client.busy and self.now < limit_s:
            self.now = round(self.now + dt, 6)
            self.up.extend(self.client.tick(self.now))
            self.down.extend(self.server.tick(self.now))
            self.deliver()
        # let the vehicle settle too (its own timeouts)
        for _ in range(100):
            self.now = round(self.now + dt, 6)
            self.down.extend(self.server.tick(self.now))
            self.deliver()
        return self.client.outcome


def _pair(**server_kwargs):
    changes = []
    server = MissionServer(*VEHICLE, on_mission_changed=changes.append, **server_kwargs)
    client = MissionClient(*VEHICLE, own_system=GCS[0], own_component=GCS[1])
    return server, client, changes


def _mission() -> list[MissionItem]:
    return square_mission(50.0, 20.0, HOME_LAT, HOME_LON, 5.0)


def _key(item) -> tuple:
    return tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in astuple(item))


def _as_stored(items):
    """Compare a ground-station item with a StoredItem of the vehicle field by field."""
    return [_key(i) for i in items]


def _upload(server, client, items, drop=None):
    net = Net(server, client, drop)
    return net.run(client.start_upload(items, net.now)), net


def _download(server, client, drop=None):
    net = Net(server, client, drop)
    return net.run(client.start_download(net.now)), net


def test_upload_and_download_7_items():
    server, client, changes = _pair()
    items = _mission()
    assert len(items) == 7
    outcome, net = _upload(server, client, items)
    assert outcome.ok and outcome.operation is Operation.UPLOAD
    assert outcome.mav_result == mavlink2.MAV_MISSION_ACCEPTED
    assert _as_stored(server.items) == _as_stored(items)
    assert len(changes) == 1 and changes[0] == server.items
    assert server.state is ServerState.IDLE
    # 1 count + 7 items up, 7 requests + ack + MISSION_CURRENT down
    assert sum(1 for _, d, _ in net.log if d == "up") == 8
    assert [t for _, d, t in net.log if d == "down"].count("MISSION_REQUEST_INT") == 7

    outcome, net = _download(server, client)
    assert outcome.ok and outcome.operation is Operation.DOWNLOAD
    assert [_key(i) for i in outcome.items] == [_key(replace(i, current=1 if i.seq == 0 else 0)) for i in items]
    assert net.log[-1][1:] == ("up", "MISSION_ACK")
    assert server.state is ServerState.IDLE  # the final ACK closed the download


def test_second_item_lost_once_recovers_by_retry():
    server, client, changes = _pair()
    dropped = []

    def drop(direction, msg):
        if direction == "up" and msg.get_type() == "MISSION_ITEM_INT" and msg.seq == 1 and not dropped:
            dropped.append(msg.seq)
            return True
        return False

    outcome, net = _upload(server, client, _mission(), drop)
    assert dropped == [1]
    assert outcome.ok
    assert _as_stored(server.items) == _as_stored(_mission())
    requests_for_1 = [t for t, d, m in net.log if d == "down" and m == "MISSION_REQUEST_INT"]
    assert len(requests_for_1) == 8  # one re-request
    # the vehicle re-requested after its 250 ms item timeout
    lost_at = next(t for t, d, m in net.log if m == "MISSION_ITEM_INT")
    assert net.now > lost_at + 0.25


@pytest.mark.parametrize(
    "lost",
    [
        ("up", "MISSION_COUNT", None),
        ("down", "MISSION_REQUEST_INT", 0),
        ("down", "MISSION_REQUEST_INT", 3),
        ("down", "MISSION_ACK", None),
    ],
)
def test_upload_survives_any_single_loss(lost):
    server, client, changes = _pair()
    gone = []

    def drop(direction, msg):
        d, mtype, seq = lost
        if not gone and direction == d and msg.get_type() == mtype and (seq is None or msg.seq == seq):
            gone.append(1)
            return True
        return False

    outcome, _ = _upload(server, client, _mission(), drop)
    assert gone and outcome.ok, outcome
    assert _as_stored(server.items) == _as_stored(_mission())
    assert len(changes) == 1


def test_download_second_item_lost_once():
    server, client, _ = _pair()
    _upload(server, client, _mission())
    gone = []

    def drop(direction, msg):
        if not gone and direction == "down" and msg.get_type() == "MISSION_ITEM_INT" and msg.seq == 1:
            gone.append(1)
            return True
        return False

    outcome, _ = _download(server, client, drop)
    assert gone and outcome.ok and len(outcome.items) == 7


@pytest.mark.parametrize(
    "bad, expected",
    [
        (lambda i: replace(i, command=999), mavlink2.MAV_MISSION_UNSUPPORTED),
        (lambda i: replace(i, frame=mavlink2.MAV_FRAME_LOCAL_ENU, x=10.0, y=5.0), mavlink2.MAV_MISSION_UNSUPPORTED_FRAME),
        (lambda i: replace(i, frame=mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT), mavlink2.MAV_MISSION_UNSUPPORTED_FRAME),
        (lambda i: replace(i, x=91 * 10**7), mavlink2.MAV_MISSION_INVALID_PARAM5_X),
        (lambda i: replace(i, y=-181 * 10**7), mavlink2.MAV_MISSION_INVALID_PARAM6_Y),
        (lambda i: replace(i, z=math.nan), mavlink2.MAV_MISSION_INVALID_PARAM7),
    ],
)
def test_bad_item_refused_and_old_mission_kept(bad, expected):
    server, client, changes = _pair()
    assert _upload(server, client, _mission())[0].ok
    old = server.items
    items = _mission()
    items[3] = bad(items[3])
    outcome, net = _upload(server, client, items)
    assert outcome.result is MissionResult.DENIED
    assert outcome.mav_result == expected
    assert outcome.mav_result_name == mavlink2.enums["MAV_MISSION_RESULT"][expected].name
    assert "item 3" in outcome.detail
    assert server.items is old and len(changes) == 1
    assert server.state is ServerState.IDLE
    # the upload stopped at the bad item
    assert [m for _, d, m in net.log if d == "up"].count("MISSION_ITEM_INT") == 4


def test_nan_latitude_cannot_be_uploaded():
    """MISSION_ITEM_INT has no NaN: the client refuses before sending anything."""
    server, client, _ = _pair()
    items = _mission()
    items[2] = replace(items[2], x=math.nan)
    with pytest.raises(ValueError):
        client.start_upload(items, 0.0)
    assert not client.busy


def test_clear():
    server, client, changes = _pair()
    _upload(server, client, _mission())
    net = Net(server, client)
    outcome = net.run(client.start_clear(0.0))
    assert outcome.ok and outcome.operation is Operation.CLEAR
    assert server.items == () and changes[-1] == ()
    outcome, _ = _download(server, client)
    assert outcome.ok and outcome.items == ()


def test_clear_ack_lost_retries():
    server, client, changes = _pair()
    _upload(server, client, _mission())
    gone = []

    def drop(direction, msg):
        if not gone and direction == "down" and msg.get_type() == "MISSION_ACK":
            gone.append(1)
            return True
        return False

    outcome = Net(server, client, drop).run(client.start_clear(0.0))
    assert gone and outcome.ok and server.items == ()
    assert len(changes) == 2  # the repeated CLEAR_ALL did not report a second change


def test_empty_upload_clears():
    server, client, changes = _pair()
    _upload(server, client, _mission())
    outcome, _ = _upload(server, client, [])
    assert outcome.ok and server.items == () and changes[-1] == ()


def test_timeout_when_vehicle_is_silent():
    server, client, _ = _pair()
    net = Net(server, client, drop=lambda direction, msg: direction == "up")
    outcome = net.run(client.start_upload(_mission(), 0.0))
    assert outcome.result is MissionResult.TIMEOUT
    # 1 + 5 retries of MISSION_COUNT 1.5 s apart, then the cancel ACK
    sent = [(t, m) for t, d, m in net.log if d == "up"]
    assert [m for _, m in sent] == ["MISSION_COUNT"] * 6 + ["MISSION_ACK"]
    assert sent[-1][0] == pytest.approx(9.0)

    client2 = MissionClient(*VEHICLE, own_system=GCS[0], own_component=GCS[1])
    net = Net(server, client2, drop=lambda direction, msg: direction == "down")
    outcome = net.run(client2.start_download(0.0))
    assert outcome.result is MissionResult.TIMEOUT and outcome.operation is Operation.DOWNLOAD


def test_vehicle_gives_up_when_gcs_goes_silent_mid_upload():
    server, client, changes = _pair()
    assert _upload(server, client, _mission())[0].ok
    old = server.items

    def drop(direction, msg):
        return direction == "up" and msg.get_type() == "MISSION_ITEM_INT" and msg.seq >= 2

    outcome, net = _upload(server, client, _mission(), drop)
    # the vehicle re-requested 5 times (250 ms apart), then cancelled
    downs = [m for _, d, m in net.log if d == "down"]
    assert downs.count("MISSION_REQUEST_INT") == 3 + 5
    assert outcome.result is MissionResult.CANCELLED
    assert outcome.mav_result == mavlink2.MAV_MISSION_OPERATION_CANCELLED
    assert server.items is old and len(changes) == 1 and server.state is ServerState.IDLE


def test_client_cancel_keeps_old_mission():
    server, client, changes = _pair()
    _upload(server, client, _mission())
    old = server.items
    net = Net(server, client)
    net.up.extend(client.start_upload(_mission()[:3], 0.0))
    # deliver COUNT only: the vehicle requests item 0, the client answers it
    out = net.up.popleft()
    net.down.extend(server.handle(net._wire(out.msg, net.gcs_mav), 0.0))
    assert server.state is ServerState.RECEIVING
    net.down.clear()
    net.up.extend(client.cancel(0.1))
    net.deliver()
    assert client.outcome.result is MissionResult.CANCELLED
    assert server.state is ServerState.IDLE and server.items is old
    assert client.cancel(0.2) == []


def test_busy_client_refuses_second_operation():
    _, client, _ = _pair()
    client.start_download(0.0)
    with pytest.raises(MissionBusyError):
        client.start_clear(0.0)
    assert client.progress == (0, 0)


def test_client_ignores_other_vehicles_and_stale_acks():
    _, client, _ = _pair()
    client.start_upload(_mission(), 0.0)
    other = mavlink2.MAVLink(None, srcSystem=2, srcComponent=1)
    wire = lambda m, mav: mavlink2.MAVLink(None).decode(bytearray(m.pack(mav)))  # noqa: E731
    assert client.handle(wire(mavlink2.MAVLink_mission_request_int_message(*GCS, 0, 0), other), 0.1) == []
    veh = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    # an ACCEPTED before the last item was sent belongs to an older operation
    assert client.handle(wire(mavlink2.MAVLink_mission_ack_message(*GCS, 0, 0), veh), 0.1) == []
    # addressed to another GCS
    assert client.handle(wire(mavlink2.MAVLink_mission_request_int_message(250, 190, 0, 0), veh), 0.1) == []
    assert client.busy and client.progress == (0, 7)
    out = client.handle(wire(mavlink2.MAVLink_mission_request_int_message(*GCS, 0, 0), veh), 0.1)
    assert [o.msg.get_type() for o in out] == ["MISSION_ITEM_INT"] and client.progress == (1, 7)


def test_on_done_callback_and_legacy_request():
    done = []
    client = MissionClient(*VEHICLE, own_system=GCS[0], own_component=GCS[1], on_done=done.append)
    outs = client.start_upload(_mission()[:2], 0.0)
    assert outs[0].msg.get_type() == "MISSION_COUNT" and outs[0].msg.count == 2
    veh = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    wire = lambda m, mav: mavlink2.MAVLink(None).decode(bytearray(m.pack(mav)))  # noqa: E731
    # a vehicle using the deprecated MISSION_REQUEST still gets MISSION_ITEM_INT
    out = client.handle(wire(mavlink2.MAVLink_mission_request_message(*GCS, 0, 0), veh), 0.1)
    assert out[0].msg.get_type() == "MISSION_ITEM_INT" and out[0].dest == VEHICLE
    out = client.cancel(0.2)
    assert [(o.msg.get_type(), o.msg.type) for o in out] == [("MISSION_ACK", mavlink2.MAV_MISSION_OPERATION_CANCELLED)]
    assert len(done) == 1 and done[0].result is MissionResult.CANCELLED and done[0] is client.outcome
