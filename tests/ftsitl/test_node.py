"""What the two node processes share (ftsitl/node.py): the peer table, UDP sockets, the
counters line printed when a node stops."""
import errno
import io
import json
import select
import socket

import pytest

from ftsitl.node import Budget, Peers, PortInUse, poller, run_report, send_to, udp_socket, wait_ms


def test_peers_keep_first_heard_order_and_a_full_table_keeps_its_peers():
    p = Peers(max_peers=3, ttl_s=10.0)
    for k, addr in enumerate(["a", "b", "c"]):
        p.heard(addr, float(k))
    p.heard("a", 5.0)                       # heard again: keeps its place, new time
    assert list(p) == ["a", "b", "c"] and len(p) == 3 and "b" in p
    assert not p.heard("d", 6.0)            # one too many: refused, nobody pushed out
    assert list(p) == ["a", "b", "c"] and "d" not in p and p.refused == 1
    p.expire(12.5)                          # "b" (1.0) and "c" (2.0) silent too long
    assert p.heard("d", 12.5) and list(p) == ["a", "d"]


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
    port = a.getsockname()[1]
    try:
        with pytest.raises(PortInUse, match=rf"udp 127.0.0.1:{port} is in use") as e:
            udp_socket("127.0.0.1", port)
        assert e.value.errno == errno.EADDRINUSE and isinstance(e.value, OSError)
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


def test_strangers_heartbeating_fast_cannot_push_a_peer_out():
    p = Peers(max_peers=3, ttl_s=10.0)
    assert p.heard("gcs", 0.0)                          # a heartbeat-only ground station
    for k in range(10):                                    # 10 strangers, 20 Hz, for a second
        for i in range(20):
            p.heard(f"s{k}", 0.05 * i + 0.001 * k)
    assert list(p) == ["gcs", "s0", "s1"] and p.refused == 8 * 20
    # a trusted newcomer (it sent an authorised request) replaces the longest silent untrusted
    assert p.heard("op", 2.0, trusted=True) and list(p) == ["s0", "s1", "op"] and p.trusted("op")
    assert p.heard("op2", 3.0, trusted=True) and p.heard("op3", 4.0, trusted=True)
    assert list(p) == ["op", "op2", "op3"]
    assert p.heard("op4", 5.0, trusted=True)              # all trusted: the longest silent goes
    assert list(p) == ["op2", "op3", "op4"]
    assert not p.heard("s99", 6.0) and "s99" not in p     # a stranger cannot replace a trusted one
    p.expire(100.0)
    assert len(p) == 0 and not p.trusted("op")


def test_budget_refills_at_its_rate_and_keeps_senders_apart():
    b = Budget(rate=10.0, burst=20.0, max_senders=2)
    assert all(b.spend("a", 1.0, 0.0) for _ in range(20)) and not b.spend("a", 1.0, 0.0)
    assert b.spend("b", 20.0, 0.0)                          # another sender has its own bucket
    assert not b.spend("a", 2.0, 0.1) and b.spend("a", 1.0, 0.1)   # 0.1 s later: 1 unit back
    assert b.spend("a", 20.0, 10.0) and not b.spend("a", 0.5, 10.0)  # full again, no more than burst
    b.spend("c", 1.0, 11.0)                                 # a third sender: the idle one ("b") goes
    assert b.spend("b", 20.0, 11.0) and b.refused == 3


def test_poller_looks_without_reading_and_waits_in_whole_milliseconds():
    import time

    a, b = udp_socket("127.0.0.1", 0), udp_socket("127.0.0.1", 0)
    try:
        look, look_a = poller(a, b), poller(a)
        assert look(0) == [] and look_a(0) == []
        t0 = time.monotonic()
        assert look(wait_ms(0.002)) == []              # a wait that times out
        assert time.monotonic() - t0 >= 0.0015
        send_to(b, b"x", a.getsockname())
        assert look(wait_ms(1.0)) == [(a.fileno(), select.POLLIN)]
        assert look_a(0) == [(a.fileno(), select.POLLIN)]  # a look does not consume it
        assert a.recvfrom(64)[0] == b"x"
        assert look(0) == []
        send_to(a, b"y", b.getsockname())
        assert look_a(0) == [] and look(0) == [(b.fileno(), select.POLLIN)]
    finally:
        a.close()
        b.close()
    assert wait_ms(-1.0) == 0.0 and wait_ms(0.25) == 250.0
