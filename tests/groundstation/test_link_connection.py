"""The ground station's socket on loopback: bounded waits on the link's own clock, where
messages go (the vehicle's address, a given one, the udpout peer), what is counted and
dropped, STATUSTEXT reassembly, the .tlog of both directions, the heartbeat schedule."""
from __future__ import annotations

import os
import socket

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from groundstation.link import Connection, LinkError, LinkTimeout  # noqa: E402
from groundstation.telemetry.tlog import read_tlog  # noqa: E402


class ManualClock:
    """Simulated seconds: ``step`` added at every reading (0: only ``now = ...`` moves it)."""

    def __init__(self, step=0.0):
        self.now = 0.0
        self.step = step

    def __call__(self):
        self.now += self.step
        return self.now


class Peer:
    """A raw MAVLink peer on its own loopback socket (sysid/compid given)."""

    def __init__(self, sysid=1, compid=1):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.5)
        self.addr = self.sock.getsockname()
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.parser = mavlink2.MAVLink(None)

    def send(self, msg, to):
        self.sock.sendto(self.pack(msg), to)

    def pack(self, msg):
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        return buf

    def heartbeat(self, to):
        self.send(self.mav.heartbeat_encode(2, 12, 0, 0, 3), to)

    def received(self, timeout=0.5):
        """Message types received within ``timeout`` s (or until a quiet 0.05 s after one)."""
        out = []
        self.sock.settimeout(timeout)
        try:
            while True:
                data = self.sock.recv(65536)
                out += [m.get_type() for m in self.parser.parse_buffer(data) or []]
                self.sock.settimeout(0.05)
        except socket.timeout:
            return out

    def close(self):
        self.sock.close()


@pytest.fixture
def peers():
    made = []

    def make(*ids):
        p = Peer(*ids)
        made.append(p)
        return p
    yield make
    for p in made:
        p.close()


def _ping(conn, **kw):
    conn.send(conn.mav.ping_encode(1, 2, 0, 0), **kw)


def test_no_heartbeat_is_a_timeout_on_the_links_clock_naming_the_url():
    clock = ManualClock(step=0.01)
    with Connection("udpin:127.0.0.1:0", clock=clock) as conn:
        with pytest.raises(LinkTimeout, match=r"^no heartbeat from udpin:127.0.0.1:0 within 0.3 s$"):
            conn.wait_heartbeat(0.3)
    assert 0.3 <= clock.now < 0.5            # it waited the 0.3 s of its clock, and no longer


def test_a_socket_that_cannot_be_opened_is_one_line():
    with pytest.raises(LinkError, match=r"^cannot open udpin:192.0.2.1:14550: "):
        Connection("udpin:192.0.2.1:14550")      # not an address of this machine


def test_messages_go_to_the_vehicle_once_it_was_heard(peers):
    autopilot, plant = peers(1, 1), peers(1, 25)
    with Connection("udpin:127.0.0.1:0", heartbeat_hz=0, target_system=1) as conn:
        me = conn.local_address
        assert conn.destinations() == []                  # nothing heard: nowhere
        plant.send(plant.mav.named_value_int_encode(0, b"SIM_HELD", 0), me)
        assert conn.wait_for("NAMED_VALUE_INT", 2.0).value == 0
        assert conn.destinations() == [plant.addr]         # before the vehicle: whoever was heard
        autopilot.heartbeat(me)
        conn.wait_heartbeat(2.0)
        assert conn.addresses == {(1, 25): plant.addr, (1, 1): autopilot.addr}
        _ping(conn)
        assert autopilot.received() == ["PING"] and plant.received(0.1) == []
        _ping(conn, to=plant.addr)                         # or to a given address
        assert plant.received() == ["PING"] and autopilot.received(0.1) == []


def test_udpout_sends_to_its_address_and_the_heartbeat_keeps_its_schedule(peers):
    vehicle = peers(1, 1)
    clock = ManualClock()
    with Connection(f"udpout:127.0.0.1:{vehicle.addr[1]}", heartbeat_hz=1.0, clock=clock) as conn:
        assert vehicle.received() == ["HEARTBEAT"]           # at once
        for t in (0.5, 0.99):
            clock.now = t
            conn.poll(0.0)
        assert vehicle.received(0.1) == []
        clock.now = 1.0
        conn.poll(0.0)
        assert vehicle.received() == ["HEARTBEAT"]
        clock.now = 3.7                                      # late: one, then every second from now
        conn.poll(0.0)
        conn.poll(0.0)
        assert vehicle.received() == ["HEARTBEAT"]
        clock.now = 4.7
        conn.poll(0.0)
        assert vehicle.received() == ["HEARTBEAT"]


def test_no_heartbeat_at_all_with_rate_zero(peers):
    vehicle = peers(1, 1)
    with Connection(f"udpout:127.0.0.1:{vehicle.addr[1]}", heartbeat_hz=0) as conn:
        conn.poll(0.05)
        assert vehicle.received(0.1) == []
        _ping(conn)
        assert vehicle.received() == ["PING"]


def test_bad_datagrams_are_counted_and_dropped(peers):
    vehicle = peers(1, 1)
    with Connection("udpin:127.0.0.1:0", heartbeat_hz=0) as conn:
        me = conn.local_address
        good = vehicle.pack(vehicle.mav.heartbeat_encode(2, 12, 0, 0, 3))
        bad_crc = bytearray(vehicle.pack(vehicle.mav.heartbeat_encode(2, 12, 0, 0, 3)))
        bad_crc[-1] ^= 0xFF
        for data in (b"\x00garbage", bytes(bad_crc), good[:7], good[7:], good):
            vehicle.sock.sendto(data, me)
        got = []
        for _ in range(20):
            got += conn.poll(0.05)
            if conn.stats.total:
                break
        assert [m.get_type() for m in got] == ["HEARTBEAT"]  # a partial frame never joins the next datagram
        assert conn.stats.total == 1 and conn.stats.bad >= 3
        assert conn.heartbeats[(1, 1)] is got[0] and conn.last["HEARTBEAT"] is got[0]


def test_statustext_chunks_become_one_text_with_its_time(peers):
    vehicle = peers(1, 1)
    clock = ManualClock(step=0.001)          # moves, so that every wait ends
    with Connection("udpin:127.0.0.1:0", heartbeat_hz=0, clock=clock) as conn:
        me = conn.local_address
        vehicle.send(vehicle.mav.statustext_encode(6, b"early"), me)
        assert conn.wait_statustext(lambda st: st.text == "early", 2.0, since=0.0).time < 1.0
        clock.now = 5.0
        head = "x" * 50
        vehicle.send(vehicle.mav.statustext_encode(2, head.encode(), 7, 0), me)
        vehicle.send(vehicle.mav.statustext_encode(2, b"tail", 7, 1), me)
        st = conn.wait_statustext(lambda st: st.severity == 2, 2.0)
        assert st.text == head + "tail" and 5.0 <= st.time < 6.0 and (st.sysid, st.compid) == (1, 1)
        assert st.severity_name == "CRITICAL"
        assert [s.text for s in conn.statustexts] == ["early", head + "tail"]
        assert conn.wait_statustext(lambda st: st.text == "early", 0.05) is None   # it came before "now"


def test_listeners_see_every_message_until_removed(peers):
    vehicle = peers(1, 1)
    with Connection("udpin:127.0.0.1:0", heartbeat_hz=0) as conn:
        seen = []
        fn = conn.add_listener(lambda m: seen.append(m.get_type()))
        vehicle.heartbeat(conn.local_address)
        conn.wait_heartbeat(2.0)
        conn.remove_listener(fn)
        vehicle.heartbeat(conn.local_address)
        conn.wait_heartbeat(2.0)
        assert seen == ["HEARTBEAT"]


def test_decode_only_drops_the_other_datagrams_unread_and_none_decodes_all_again(peers):
    vehicle = peers(1, 1)
    with Connection("udpin:127.0.0.1:0", heartbeat_hz=0) as conn:
        me = conn.local_address
        conn.decode_only([mavlink2.MAVLINK_MSG_ID_ATTITUDE])
        vehicle.heartbeat(me)
        vehicle.send(vehicle.mav.attitude_encode(1234, 0.1, 0.2, 0.3, 0, 0, 0), me)
        got = conn.wait_for("ATTITUDE", 2.0)
        assert got.time_boot_ms == 1234 and conn.skipped == 1 and conn.heartbeats == {}
        conn.decode_only(None)
        vehicle.heartbeat(me)
        conn.wait_heartbeat(2.0)
        assert conn.skipped == 1


def test_holds_message_reads_the_frame_headers():
    from ftsitl.mavlink.datagram import holds_message
    v2 = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    v1 = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    v1.WIRE_PROTOCOL_VERSION = "1.0"
    hb = v2.heartbeat_encode(2, 12, 0, 0, 3).pack(v2)
    att = v2.attitude_encode(1, 0, 0, 0, 0, 0, 0).pack(v2)
    signer = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    signer.signing.secret_key, signer.signing.sign_outgoing, signer.signing.timestamp = bytes(32), True, 1
    signed_hb = signer.heartbeat_encode(2, 12, 0, 0, 3).pack(signer)
    att_v1 = mavlink2.MAVLink_attitude_message(1, 0, 0, 0, 0, 0, 0).pack(v1, force_mavlink1=True)
    ids = {mavlink2.MAVLINK_MSG_ID_ATTITUDE}
    assert not holds_message(hb, ids) and holds_message(att, ids) and holds_message(att_v1, ids)
    assert holds_message(hb + att, ids) and holds_message(signed_hb + att, ids)
    assert not holds_message(signed_hb, ids)
    assert not holds_message(b"", ids) and holds_message(b"\x00garbage", ids) and holds_message(hb[:5], ids)


def test_the_tlog_records_both_directions(tmp_path, peers):
    vehicle = peers(1, 1)
    path = tmp_path / "gcs.tlog"
    with Connection(f"udpout:127.0.0.1:{vehicle.addr[1]}", tlog=path) as conn:
        assert vehicle.received() == ["HEARTBEAT"]
        vehicle.send(vehicle.mav.attitude_encode(10, 0.1, 0.2, 0.3, 0, 0, 0), conn.local_address)
        conn.wait_for("ATTITUDE", 2.0)
    records = list(read_tlog(path))
    assert [m.get_type() for _, m in records] == ["HEARTBEAT", "ATTITUDE"]
    assert [m.get_srcSystem() for _, m in records] == [255, 1]
