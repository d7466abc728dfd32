"""groundstation/link/tcp.py through the Link: ``tcp:`` connects to a TCP server that speaks
MAVLink (a frame cut across two reads is kept), ``tcpin:`` takes a client's connection, and a
TCP URL where nothing listens is one clear line (the vehicle serves UDP only). Loopback
sockets on ports picked free at run time; every wait is bounded."""
from __future__ import annotations

import select
import socket

import pytest

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.datagram import new_parser, parse_stream
from groundstation.link import Link, LinkError

VEHICLE = (7, 1)


def heartbeat_bytes() -> bytes:
    mav = mavlink2.MAVLink(None, srcSystem=VEHICLE[0], srcComponent=VEHICLE[1])
    return mav.heartbeat_encode(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4, 0, 0, 3).pack(mav)


def read_messages(sock: socket.socket, timeout: float = 5.0) -> list:
    """What the link sent us: the messages of the bytes that came within ``timeout`` s."""
    parser, stats = new_parser(), dict(bad_datagrams=0, truncated=0, bad_frames=0)
    msgs = []
    ready, _, _ = select.select([sock], [], [], timeout)
    while ready:
        data = sock.recv(4096)
        if not data:
            break
        msgs += parse_stream(parser, data, stats)
        ready, _, _ = select.select([sock], [], [], 0.2)
    return msgs


def test_tcp_connects_and_a_frame_cut_in_two_arrives_whole():
    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]
    try:
        with Link(f"tcp:127.0.0.1:{port}") as link:       # sends its GCS heartbeat at once
            conn, _ = server.accept()
            hb = heartbeat_bytes()
            conn.sendall(hb[:5])
            link.poll(0.2)                               # half a frame: nothing yet, nothing lost
            conn.sendall(hb[5:] + hb)
            got = link.wait_heartbeat(5.0)
            assert (got.get_srcSystem(), got.get_srcComponent()) == VEHICLE and link.target_system == 7
            assert link.stats.bad == 0
            sent = read_messages(conn)
            assert any(m.get_type() == "HEARTBEAT" and m.type == mavlink2.MAV_TYPE_GCS for m in sent)
            conn.close()
            link.poll(0.2)                               # the server left: no exception
            link.send(link.mav.heartbeat_encode(6, 8, 0, 0, 4))
    finally:
        server.close()


def test_tcpin_takes_a_client_and_answers_it():
    with Link("tcpin:127.0.0.1:0", heartbeat_hz=0) as link:
        port = link.local_address[1]
        assert port > 0
        link.poll(0.05)                                  # nobody yet: nothing, no error
        client = socket.create_connection(("127.0.0.1", port), timeout=5)
        try:
            link.poll(0.2)                               # accepted
            client.sendall(heartbeat_bytes())
            assert link.wait_heartbeat(5.0).get_srcSystem() == VEHICLE[0]
            link.send(link.mav.param_request_list_encode(7, 1))
            assert [m.get_type() for m in read_messages(client)] == ["PARAM_REQUEST_LIST"]
        finally:
            client.close()


def test_a_tcp_url_where_nothing_listens_is_one_clear_line():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()                                            # nobody listens there now
    with pytest.raises(LinkError) as e:
        Link(f"tcp:127.0.0.1:{port}")
    msg = str(e.value)
    assert msg.startswith(f"cannot open tcp:127.0.0.1:{port}: connection refused, nothing listens")
    assert "UDP only" in msg and "\n" not in msg
