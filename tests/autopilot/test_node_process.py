"""The autopilot node (autopilot/node/process.py): its simulator loop and its parameter commits."""
import io
import os
import socket

os.environ.setdefault("MAVLINK20", "1")
from autopilot.node.process import AutopilotNode  # noqa: E402
from autopilot.vehicle import Autopilot  # noqa: E402


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_zenoh_parameter_alone_re_reads_no_gains():
    ap = Autopilot()
    node = AutopilotNode(ap, sim_port=_free_port(), plant_port=_free_port(), gcs=[], log=io.StringIO())
    refreshed = []
    ap.refresh_params = lambda: refreshed.append(True)
    node._params_committed({"ZEN_RATE_ODOM": 10.0, "ZEN_BATCH_MS": 0.0})
    assert refreshed == []                                   # the topics' parameters only
    node._params_committed({"ZEN_RATE_ODOM": 50.0, "MPC_JERK_MAX": 4.0})
    assert refreshed == [True]                               # any other: the gains re-read
    assert "param ZEN_RATE_ODOM = 10" in node.log.getvalue()  # both said, as before


def test_the_loop_steps_the_newest_of_queued_samples_and_never_reads_an_empty_simulator_socket():
    """Samples queued while the node was busy: only the newest is stepped (the others counted
    stale); and while samples come one by one, the loop looks before it reads (a read of an
    empty socket raises: ftsitl.node.poller), so no read finds the socket empty after the first."""
    import threading

    import numpy as np

    from ftsitl.mavlink.datagram import new_parser, parse_datagram
    from ftsitl.mavlink.ports import PLANT_COMPID
    from sitl_plant.wire import SENSOR_DATAGRAM_MAX, encode_sensors, pack_sensor_datagram

    plant = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    plant.bind(("127.0.0.1", 0))
    plant.settimeout(10.0)
    node = AutopilotNode(Autopilot(), sim_port=_free_port(), plant_port=plant.getsockname()[1], gcs=[],
                         log=io.StringIO())
    buf = np.empty(SENSOR_DATAGRAM_MAX, np.uint8)
    wire = encode_sensors(np.zeros(16))
    parser = new_parser()
    counters = {k: 0 for k in ("bad_datagrams", "truncated", "bad_frames")}

    def send(t_usec):
        n = pack_sensor_datagram(wire, t_usec, (t_usec // 2000 * 5) & 0xFF, node.sysid, PLANT_COMPID, buf)
        plant.sendto(bytes(buf[:n]), ("127.0.0.1", node.sim.port))

    def answered():
        while True:
            for m in parse_datagram(parser, plant.recvfrom(4096)[0], counters):
                if m.get_type() == "HIL_ACTUATOR_CONTROLS":
                    return m.time_usec

    empty_reads = [0]
    real_recv = node.sim.recv

    def recv():
        try:
            return real_recv()
        except BlockingIOError:
            empty_reads[0] += 1
            raise

    node.sim.recv = recv
    gate, busy = threading.Event(), threading.Event()
    real_on_sample = node._on_sample

    def on_sample(t_usec, addr):
        real_on_sample(t_usec, addr)
        if not busy.is_set():
            busy.set()
            gate.wait(10.0)          # the node is busy while three samples queue up

    node._on_sample = on_sample
    result = {}
    runner = threading.Thread(target=lambda: result.update(node.run()), daemon=True)
    runner.start()
    try:
        for _ in range(200):         # the node binds its socket after compiling
            if node.sim.sock is not None:
                break
            threading.Event().wait(0.05)
        send(2000)
        assert answered() == 2000 and busy.wait(10.0)
        for t in (4000, 6000, 8000):
            send(t)
        threading.Event().wait(0.1)
        gate.set()
        assert answered() == 8000    # 4000 and 6000 were stale
        reads_before = empty_reads[0]
        for k in range(5, 45):
            send(k * 2000)
            assert answered() == k * 2000
        assert empty_reads[0] == reads_before
    finally:
        gate.set()
        node.stop()
        runner.join(10.0)
        plant.close()
    assert result["stale_samples"] == 2 and result["sensor_steps"] == 42
