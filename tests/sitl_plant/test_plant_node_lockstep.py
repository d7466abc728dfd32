"""The plant node's lockstep wait for the autopilot's answer (sitl_plant/node/process.py), with
a fake autopilot on loopback: every tick is answered, and the wait looks before it reads (a read
of an empty socket raises: ftsitl.node.poller), unpaced (polling) and paced alike."""
import os
import socket
import threading

import pytest

os.environ.setdefault("MAVLINK20", "1")
from ftsitl.mavlink import mavlink2  # noqa: E402
from ftsitl.mavlink.datagram import new_parser, parse_datagram  # noqa: E402
from sitl_plant.airframe import default_airframe  # noqa: E402
from sitl_plant.node import process  # noqa: E402
from sitl_plant.world import World  # noqa: E402


class CountingSocket(socket.socket):
    """A UDP socket that counts the reads that found nothing."""
    empty_reads = 0

    def recvfrom(self, *args):
        try:
            return super().recvfrom(*args)
        except BlockingIOError:
            CountingSocket.empty_reads += 1
            raise


def _counting_udp_socket(host, port, rcvbuf=0):
    sock = CountingSocket(socket.AF_INET, socket.SOCK_DGRAM)
    if rcvbuf > 0:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    sock.bind((host, port))
    sock.setblocking(False)
    return sock


def _fake_autopilot(sock, stop, answered):
    """Answers each sensor set (its ODOMETRY's time) with a HIL_ACTUATOR_CONTROLS, disarmed."""
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    parser = new_parser()
    counters = {k: 0 for k in ("bad_datagrams", "truncated", "bad_frames")}
    while not stop.is_set():
        try:
            data, addr = sock.recvfrom(4096)
        except socket.timeout:
            continue
        for m in parse_datagram(parser, data, counters):
            if m.get_type() == "ODOMETRY":
                sock.sendto(mav.hil_actuator_controls_encode(m.time_usec, [0.0] * 16, 0, 1).pack(mav), addr)
                answered.append(m.time_usec)


@pytest.mark.parametrize("speed", [0.0, 1.0], ids=["unpaced", "paced"])
def test_every_tick_is_answered_and_the_wait_never_reads_an_empty_socket(monkeypatch, speed):
    monkeypatch.setattr(process, "udp_socket", _counting_udp_socket)
    CountingSocket.empty_reads = 0
    ap = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    ap.bind(("127.0.0.1", 0))
    ap.settimeout(0.05)
    stop, answered = threading.Event(), []
    fake = threading.Thread(target=_fake_autopilot, args=(ap, stop, answered), daemon=True)
    fake.start()
    node = process.PlantNode(World(default_airframe(), seed=0), port=0, autopilot_port=ap.getsockname()[1],
                             lockstep=True, speed=speed, duration=0.2, log=open(os.devnull, "w"))
    try:
        stats = node.run()
    finally:
        stop.set()
        fake.join(5.0)
        ap.close()
        node.log.close()
    assert stats["ticks"] == 100
    assert {k * 2000 for k in range(100)} <= set(answered)   # (a loaded machine may resend one)
    assert CountingSocket.empty_reads == 0
