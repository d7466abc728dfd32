"""One ground-station link of the autopilot node (autopilot/node/gcs_link.py) on loopback:
the default remote, the peers heard, one MAVLink sequence per link."""
import os
import select

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.node.gcs_link import GcsLink  # noqa: E402

R = mavlink2


@pytest.fixture
def gcs(loopback_udp):
    return [loopback_udp(), loopback_udp()]


def test_telemetry_goes_to_the_remote_and_to_every_peer_heard(gcs):
    remote, peer = gcs
    ln = GcsLink("127.0.0.1", 0, remote.getsockname(), sysid=2, compid=1)
    try:
        assert ln.targets() == [remote.getsockname()]
        ln.peers.heard(peer.getsockname(), 0.0)
        assert ln.targets() == [remote.getsockname(), peer.getsockname()]
        ln.peers.heard(remote.getsockname(), 0.1)            # the remote heard: listed once
        assert ln.targets() == [peer.getsockname(), remote.getsockname()]
        hb = R.MAVLink(None, 2, 1).heartbeat_encode(2, 12, 0, 0, 0)
        ln.broadcast_msg(hb)
        ln.broadcast_msg(hb)
        parser = R.MAVLink(None)
        for s in (remote, peer):
            a = parser.parse_buffer(s.recvfrom(4096)[0])[0]
            b = parser.parse_buffer(s.recvfrom(4096)[0])[0]
            assert (a.get_srcSystem(), a.get_srcComponent()) == (2, 1)
            assert b.get_seq() == (a.get_seq() + 1) & 0xFF             # this link's own sequence
        ln.send(b"x", ("127.0.0.1", 9))                                # nobody there: no error
    finally:
        ln.close()


def test_recv_reads_what_a_ground_station_sends(gcs):
    ln = GcsLink("127.0.0.1", 0, None)
    try:
        assert ln.targets() == []
        with pytest.raises(BlockingIOError):
            ln.recv()
        gcs[0].sendto(b"hello", ln.local)
        assert select.select([ln.sock], [], [], 2.0)[0]
        data, addr = ln.recv()
        assert data == b"hello" and addr == gcs[0].getsockname()
    finally:
        ln.close()


def test_messages_due_together_go_in_as_few_datagrams_as_fit(gcs):
    from autopilot.node.gcs_link import BUNDLE_BYTES
    remote, _ = gcs
    ln = GcsLink("127.0.0.1", 0, remote.getsockname(), sysid=2, compid=1)
    try:
        mav = R.MAVLink(None, 2, 1)
        values = [mav.named_value_float_encode(k, b"FDD_L%d" % k, 0.5) for k in range(11)]
        ln.broadcast_msgs(values)
        parser = R.MAVLink(None)
        got = parser.parse_buffer(remote.recvfrom(4096)[0])
        assert [m.name for m in got] == ["FDD_L%d" % k for k in range(11)]   # one datagram, in order
        assert [m.get_seq() for m in got] == list(range(11))
        texts = [mav.statustext_encode(6, b"x" * 50) for _ in range(40)]   # 40 x 63 bytes: split
        ln.broadcast_msgs(texts)
        sizes, seqs = [], []
        while len(seqs) < 40:
            data = remote.recvfrom(4096)[0]
            sizes.append(len(data))
            seqs += [m.get_seq() for m in parser.parse_buffer(data)]
        assert max(sizes) <= BUNDLE_BYTES and len(sizes) == 2 and seqs == list(range(11, 51))
        ln.broadcast_msgs([])                                               # nothing due: nothing sent
        assert not select.select([remote], [], [], 0.1)[0]
    finally:
        ln.close()
