"""The plant's end of the simulator link (sitl_plant/node/sim_link.py) on loopback: sensor
datagrams out on their own sequence, which actuator answers are taken."""
import os

import numpy as np
import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from ftsitl.node import udp_socket  # noqa: E402
from sitl_plant.node.sim_link import TICK_US, SensorLink  # noqa: E402

R = mavlink2


def stats():
    return dict(sensor_sends=0, foreign_actuators=0, stale_actuators=0)


def actuators(t_usec, controls=(0.5, 0.25, 1.0, 0.0), armed=True, src=(1, 1)):
    m = R.MAVLink_hil_actuator_controls_message(t_usec, list(controls) + [0.0] * 12,
                                                R.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0, 1)
    m._header = R.MAVLink_header(m.id, srcSystem=src[0], srcComponent=src[1])
    return m


@pytest.fixture
def autopilot_sock(loopback_udp):
    return loopback_udp()


def make_link(autopilot_sock, lockstep=True):
    ln = SensorLink(autopilot_sock.getsockname(), sysid=1, compid=25, lockstep=lockstep, w_max=400.0,
                    stats=stats())
    ln.sock = udp_socket("127.0.0.1", 0)
    return ln


def test_one_datagram_per_sample_on_its_own_sequence(autopilot_sock):
    ln = make_link(autopilot_sock)
    try:
        meas = np.r_[1.0, 2.0, 3.0, np.zeros(9), 100.0, 110.0, 120.0, 130.0]
        parser = R.MAVLink(None)
        seqs = []
        for tick in (0, 1, 2):
            ln.send_sample(meas, tick)
            msgs = parser.parse_buffer(autopilot_sock.recvfrom(4096)[0])
            assert [m.get_type() for m in msgs] == ["ODOMETRY"] + ["RAW_RPM"] * 4
            assert msgs[0].time_usec == tick * TICK_US
            assert (msgs[0].x, msgs[0].y, msgs[0].z) == (1.0, -2.0, -3.0)          # paper -> NED
            assert [(m.get_srcSystem(), m.get_srcComponent()) for m in msgs] == [(1, 25)] * 5
            seqs.append([m.get_seq() for m in msgs])
        assert seqs == [[0, 1, 2, 3, 4], [5, 6, 7, 8, 9], [10, 11, 12, 13, 14]]
        ln.resend()
        again = parser.parse_buffer(autopilot_sock.recvfrom(4096)[0])
        assert again[0].time_usec == 2 * TICK_US and ln.stats["sensor_sends"] == 4
    finally:
        ln.sock.close()


def test_lockstep_takes_only_the_awaited_answer_of_the_autopilot(autopilot_sock):
    ln = make_link(autopilot_sock)
    try:
        assert list(ln.command) == [0.0] * 4 and not ln.armed
        assert not ln.on_actuators(actuators(0), from_ap=True, now=1.0)            # nothing awaited
        ln.expect(3)
        assert not ln.on_actuators(actuators(3 * TICK_US), from_ap=False, now=1.0)  # another address
        assert not ln.on_actuators(actuators(3 * TICK_US, src=(2, 1)), from_ap=True, now=1.0)
        assert not ln.on_actuators(actuators(2 * TICK_US), from_ap=True, now=1.0)   # an older answer
        assert ln.stats["foreign_actuators"] == 2 and ln.stats["stale_actuators"] == 2
        assert ln.last_answer is None
        assert ln.on_actuators(actuators(3 * TICK_US), from_ap=True, now=1.5)
        assert ln.got and ln.armed and ln.last_answer == 1.5
        np.testing.assert_allclose(ln.command, [200.0, 100.0, 400.0, 0.0])
        assert not ln.on_actuators(actuators(3 * TICK_US), from_ap=True, now=1.6)  # a duplicate
        ln.expect(4)
        assert ln.on_actuators(actuators(4 * TICK_US, armed=False), from_ap=True, now=2.0)
        assert list(ln.command) == [0.0] * 4                                       # disarmed: rotors off
    finally:
        ln.sock.close()


def test_real_time_takes_the_latest_answer(autopilot_sock):
    ln = make_link(autopilot_sock, lockstep=False)
    try:
        assert ln.on_actuators(actuators(10 * TICK_US), from_ap=True, now=1.0)
        assert ln.on_actuators(actuators(4 * TICK_US, controls=(1.0, 1.0, 1.0, 1.0)), from_ap=True, now=1.1)
        np.testing.assert_allclose(ln.command, [400.0] * 4)
        assert not ln.on_actuators(actuators(11 * TICK_US), from_ap=False, now=1.2)
    finally:
        ln.sock.close()


def packed(t_usec, controls=(0.5, 0.25, 1.0, 0.0), armed=True, src=(1, 1), key=None):
    """The bytes pymavlink sends for :func:`actuators` (signed with ``key`` if given)."""
    mav = R.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = 1
    return mav.hil_actuator_controls_encode(t_usec, list(controls) + [0.0] * 12,
                                            R.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0, 1).pack(mav)


def test_the_datagram_reader_takes_what_on_actuators_takes_and_leaves_the_rest_to_pymavlink(autopilot_sock):
    ln = make_link(autopilot_sock)
    try:
        ln.expect(3)
        assert ln.on_actuator_datagram(packed(3 * TICK_US, src=(2, 1)), now=1.0) is None   # another sysid
        assert ln.on_actuator_datagram(packed(3 * TICK_US, key=bytes(range(32))), now=1.0) is None   # signed
        two = packed(3 * TICK_US) + packed(3 * TICK_US)
        assert ln.on_actuator_datagram(two, now=1.0) is None                   # more than the answer
        assert ln.on_actuator_datagram(packed(3 * TICK_US)[:-1], now=1.0) is None
        assert ln.on_actuator_datagram(b"", now=1.0) is None
        assert ln.on_actuator_datagram(packed(2 * TICK_US), now=1.0) is False   # an older answer: refused
        assert ln.stats["stale_actuators"] == 1 and ln.last_answer is None and not ln.armed
        assert list(ln.command) == [0.0] * 4
        assert ln.on_actuator_datagram(packed(3 * TICK_US, src=(1, 7)), now=1.5) is True   # any component
        assert ln.got and ln.armed and ln.last_answer == 1.5
        np.testing.assert_allclose(ln.command, [200.0, 100.0, 400.0, 0.0])
        assert ln.on_actuator_datagram(packed(3 * TICK_US), now=1.6) is False   # a duplicate
        ln.expect(4)
        assert ln.on_actuator_datagram(packed(4 * TICK_US, armed=False), now=2.0) is True
        assert list(ln.command) == [0.0] * 4                                   # disarmed: rotors off
    finally:
        ln.sock.close()
