"""What the two node processes share (ftsitl/node.py): the peer table, UDP sockets, the
counters line printed when a node stops."""
import io
import json
import select
import socket

import pytest

from ftsitl.node import Peers, run_report, send_to, udp_socket


def test_peers_keep_first_heard_order_and_drop_the_longest_silent():
    p = Peers(max_peers=3, ttl_s=10.0)
    for k, addr in enumerate(["a", "b", "c"]):
        p.heard(addr, float(k))
    p.heard("a", 5.0)                       # heard again: keeps its place, new time
    assert list(p) == ["a", "b", "c"] and len(p) == 3 and "b" in p
    p.heard("d", 6.0)                       # one too many: "b" (heard at 1.0) goes
    assert list(p) == ["a", "c", "d"] and "b" not in p


def test_peers_expire_after_their_ttl_and_iterate_as_a_snapshot():
    p = Peers(ttl_s=10.0)
    p.heard("a", 0.0)
    p.heard("b", 5.0)
    p.expire(10.0)
    assert list(p) == ["a", "b"]            # exactly ttl: still there
    p.expire(10.5)
    assert list(p) == ["b"]
    for addr in p:                          # changing the table while iterating is allowed
        p.heard(addr + "x", 6.0)
    assert list(p) == ["b", "bx"] and bool(p)
    p.expire(100.0)
    assert not p


def test_udp_socket_is_bound_non_blocking_and_sends_best_effort():
    a = udp_socket("127.0.0.1", 0, rcvbuf=1 << 16)
    b = udp_socket("127.0.0.1", 0)
    try:
        with pytest.raises(BlockingIOError):
            a.recvfrom(100)
        assert a.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF) >= 1 << 16
        send_to(b, b"ping", a.getsockname())
        assert select.select([a], [], [], 2.0)[0]
        assert a.recvfrom(100) == (b"ping", b.getsockname())
        port = b.getsockname()[1]
        b.close()
        send_to(a, b"x", ("127.0.0.1", port))     # nobody listening
        send_to(a, b"x", ("127.0.0.1", port))     # and the ICMP error of the first: no exception
    finally:
        a.close()


def test_udp_socket_reports_a_port_in_use():
    a = udp_socket("127.0.0.1", 0)
    try:
        with pytest.raises(OSError):
            udp_socket("127.0.0.1", a.getsockname()[1])
    finally:
        a.close()


def test_run_report_prints_the_counters_also_after_an_exception():
    log = io.StringIO()
    stats = dict(ticks=0)
    with pytest.raises(RuntimeError):
        with run_report("node_stats", stats, log):
            stats["ticks"] = 5
            raise RuntimeError("boom")
    line = json.loads(log.getvalue())
    assert line["node_stats"]["ticks"] == 5 and line["node_stats"]["wall_s"] >= 0.0
    assert stats["wall_s"] == line["node_stats"]["wall_s"]
