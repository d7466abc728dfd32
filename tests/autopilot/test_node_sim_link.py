"""The autopilot's simulator link (autopilot/node/sim_link.py): which datagrams are sensor
sets, the sensor-loss watch (pure), decoding and the lockstep answer on loopback sockets."""
import os

import numpy as np
import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.node.sim_link import SensorWatch, SimLink, SpinWindow, starts_sensor_set  # noqa: E402

R = mavlink2
NAN = float("nan")
COV = [NAN] + [0.0] * 20


def sensor_datagram(t_usec, src=(1, 25), rpm_indices=(0, 1, 2, 3), frame=1):
    mav = R.MAVLink(None, src[0], src[1])
    buf = mav.odometry_encode(t_usec, frame, 1, 1.0, 2.0, -3.0, [1.0, 0.0, 0.0, 0.0], 0.1, 0.2, 0.3,
                              0.01, 0.02, 0.03, COV, COV, 0, 0, 0).pack(mav)
    for k in rpm_indices:
        buf += mav.raw_rpm_encode(k, 600.0 * (k + 1)).pack(mav)
    return buf


def stats():
    return dict(datagrams=0, bad_datagrams=0, truncated=0, bad_frames=0, foreign=0, bad_sensor_sets=0,
                sensor_repeats=0)


@pytest.fixture
def plant_sock(loopback_udp):
    return loopback_udp()


@pytest.fixture
def link(plant_sock):
    ln = SimLink("127.0.0.1", 0, plant_sock.getsockname(), sysid=1, compid=1, lockstep=True, w_max=400.0,
                 stats=stats())
    ln.open()
    yield ln
    ln.close()


def test_a_sensor_set_is_told_by_its_first_frame():
    assert starts_sensor_set(sensor_datagram(2000))
    hb = R.MAVLink(None, 1, 25).heartbeat_encode(0, 0, 0, 0, 0).pack(R.MAVLink(None, 1, 25))
    assert not starts_sensor_set(hb)
    assert not starts_sensor_set(hb + sensor_datagram(2000))
    assert not starts_sensor_set(b"\xfd\x00")
    assert not starts_sensor_set(b"")


def test_sensor_watch_reports_connect_loss_and_return_once_each():
    w = SensorWatch(timeout_s=0.1)
    assert not w.ok and w.deadline() == float("inf")
    assert w.check(100.0) is None                  # not watching before the first sample
    w.heard(1.0)
    assert w.stepped() == "connected" and w.ok
    assert w.stepped() is None
    assert w.deadline() == pytest.approx(1.1)
    assert w.check(1.09) is None
    assert w.check(1.25) == pytest.approx(0.25) and w.lost and not w.ok
    assert w.check(2.0) is None and w.deadline() == float("inf")
    w.heard(3.0)
    assert w.lost                                  # heard, but not stepped yet
    assert w.stepped() == "back" and w.ok


def test_decode_takes_valid_sets_from_the_plant_only(link, plant_sock):
    plant = plant_sock.getsockname()
    t, rest = link.decode(sensor_datagram(4000), plant)
    assert t == 4000 and list(rest) == []
    meas = link.measurements()
    np.testing.assert_allclose(meas[0:3], [1.0, -2.0, 3.0], rtol=1e-6)       # NED -> paper, z up
    np.testing.assert_allclose(meas[12:16], [600.0 * k * 2 * np.pi / 60 for k in (1, 2, 3, 4)], rtol=1e-6)
    assert link.decode(sensor_datagram(6000), ("127.0.0.1", 9)) == (None, ())
    assert link.stats["foreign"] == 1
    for bad in (sensor_datagram(6000, src=(2, 25)), sensor_datagram(6000, src=(1, 1)),
                sensor_datagram(6000, rpm_indices=(0, 1, 2)), sensor_datagram(6000, rpm_indices=(0, 1, 2, 2)),
                sensor_datagram(6000, frame=8)):
        assert link.decode(bad, plant) == (None, ())
    assert link.stats["bad_sensor_sets"] == 5
    mav = R.MAVLink(None, 1, 25)
    other = mav.named_value_int_encode(0, b"SIM_CRASH", 1).pack(mav)
    t, rest = link.decode(other, plant)
    assert t is None and [m.get_type() for m in rest] == ["NAMED_VALUE_INT"]
    t, rest = link.decode(sensor_datagram(8000) + other, plant)
    assert t == 8000 and [m.get_type() for m in rest] == ["NAMED_VALUE_INT"]
    assert link.stats["datagrams"] == 9


def test_answer_and_repeat_on_the_link_sequence(link, plant_sock):
    parser = R.MAVLink(None)
    to_link = ("127.0.0.1", link.port)
    assert not link.repeat(2000, to_link)          # nothing answered yet
    link.last_usec = 2000
    link.answer(2000, np.array([200.0, 400.0, 800.0, -5.0]), True, plant_sock.getsockname())
    first, _ = plant_sock.recvfrom(4096)
    m = parser.parse_buffer(first)[0]
    assert m.get_type() == "HIL_ACTUATOR_CONTROLS" and m.time_usec == 2000
    assert m.mode & R.MAV_MODE_FLAG_SAFETY_ARMED and m.flags & R.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
    assert list(m.controls[:4]) == [0.5, 1.0, 1.0, 0.0] and list(m.controls[4:]) == [0.0] * 12
    assert link.repeat(2000, plant_sock.getsockname())
    again, _ = plant_sock.recvfrom(4096)
    assert again == first and link.stats["sensor_repeats"] == 1
    assert not link.repeat(4000, plant_sock.getsockname())
    link.last_usec = 4000
    link.answer(4000, np.zeros(4), False, plant_sock.getsockname())
    second = parser.parse_buffer(plant_sock.recvfrom(4096)[0])[0]
    assert second.mode & R.MAV_MODE_FLAG_SAFETY_ARMED == 0
    assert second.get_seq() == (m.get_seq() + 1) & 0xFF


def test_real_time_answers_have_no_lockstep_flag(plant_sock):
    ln = SimLink("127.0.0.1", 0, plant_sock.getsockname(), 1, 1, lockstep=False, w_max=400.0, stats=stats())
    ln.open()
    try:
        ln.answer(2000, np.zeros(4), False, plant_sock.getsockname())
        m = R.MAVLink(None).parse_buffer(plant_sock.recvfrom(4096)[0])[0]
        assert m.flags & R.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP == 0
    finally:
        ln.close()


def test_the_spin_window_polls_only_while_samples_come_within_it():
    spin = SpinWindow(300e-6)
    spin.sample(0.0)
    assert spin.answer(0.0001) == 0.0001                 # the first sample: nothing to go by
    t = 0.0001
    for _ in range(3):                                    # paced at 1x: a sample every 2 ms
        spin.sample(t + 0.0019)
        t += 0.002
        assert spin.answer(t) == t
    spin.sample(t + 0.0001)                               # unpaced: the next came 0.1 ms later
    assert spin.answer(t + 0.0002) == pytest.approx(t + 0.0002 + 300e-6)
    spin.sample(t + 0.0002 + 0.0003 + 1e-6)               # just outside the window: off again
    assert spin.answer(t + 0.001) == t + 0.001
    assert SpinWindow(0.0).answer(1.0) == 1.0 and SpinWindow(-5).spin_s == 0.0
