"""The autopilot node's telemetry (autopilot/node/telemetry.py) on a stand-in node, without
sockets: the message services 510/511/512/520 and the streams due after a sample."""
import os
from types import SimpleNamespace

import numpy as np

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.node.sim_link import SensorWatch  # noqa: E402
from autopilot.node.telemetry import NodeTelemetry  # noqa: E402
from autopilot.params import ParamStore  # noqa: E402
from autopilot.vehicle import Autopilot  # noqa: E402

R = mavlink2
NAN = float("nan")


class StandInNode:
    """What NodeTelemetry reads of an AutopilotNode, and what it sends, collected."""

    def __init__(self):
        self.ap = Autopilot(ParamStore())
        self.mav = R.MAVLink(None, 1, 1)
        self.sysid = 1
        self.home = (47.0, 8.0, 500.0)
        self.last_meas = np.r_[1.0, 2.0, 3.0, np.zeros(13)]
        self.sensors = SensorWatch(0.1)
        self.plant_crashed = False
        self.stats = dict(bad_datagrams=1, bad_frames=2, truncated=3)
        self.sim = SimpleNamespace(last_usec=-1)
        self.sent, self.said = [], []

    def broadcast(self, msg):
        self.sent.append(msg)

    def broadcast_all(self, msgs):
        self.sent.extend(msgs)

    def say(self, text):
        self.said.append(text)


def call(tel, command, *params):
    ps = list(params) + [NAN] * (7 - len(params))
    return tel.services()[command](R.MAVLink_command_long_message(1, 1, command, 0, *ps))


def test_set_and_get_message_interval():
    node = StandInNode()
    tel = NodeTelemetry(node)
    att = R.MAVLINK_MSG_ID_ATTITUDE
    assert call(tel, R.MAV_CMD_SET_MESSAGE_INTERVAL, att, 100000) == (R.MAV_RESULT_ACCEPTED, [])
    assert node.said == [f"message {att} interval 100000 us (sim time)"]
    result, [m] = call(tel, R.MAV_CMD_GET_MESSAGE_INTERVAL, att)
    assert result == R.MAV_RESULT_ACCEPTED and (m.message_id, m.interval_us) == (att, 100000)
    assert call(tel, R.MAV_CMD_SET_MESSAGE_INTERVAL, att, -1)[0] == R.MAV_RESULT_ACCEPTED
    assert call(tel, R.MAV_CMD_GET_MESSAGE_INTERVAL, att)[1][0].interval_us == -1
    hb = R.MAVLINK_MSG_ID_HEARTBEAT
    assert call(tel, R.MAV_CMD_SET_MESSAGE_INTERVAL, hb, 100000)[0] == R.MAV_RESULT_DENIED
    assert call(tel, R.MAV_CMD_GET_MESSAGE_INTERVAL, hb)[1][0].interval_us == 1000000
    assert call(tel, R.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 100000)[0] == R.MAV_RESULT_UNSUPPORTED
    assert call(tel, R.MAV_CMD_SET_MESSAGE_INTERVAL, NAN, 100000)[0] == R.MAV_RESULT_DENIED
    assert call(tel, R.MAV_CMD_SET_MESSAGE_INTERVAL, att, float("inf"))[0] == R.MAV_RESULT_DENIED
    unknown = call(tel, R.MAV_CMD_GET_MESSAGE_INTERVAL, NAN)[1][0]
    assert (unknown.message_id, unknown.interval_us) == (0, 0)
    assert len(node.said) == 2


def test_request_message_and_capabilities():
    node = StandInNode()
    tel = NodeTelemetry(node)
    result, [hb] = call(tel, R.MAV_CMD_REQUEST_MESSAGE, R.MAVLINK_MSG_ID_HEARTBEAT)
    assert result == R.MAV_RESULT_ACCEPTED and hb.get_type() == "HEARTBEAT"
    _, [home] = call(tel, R.MAV_CMD_REQUEST_MESSAGE, R.MAVLINK_MSG_ID_HOME_POSITION)
    assert (home.latitude, home.longitude, home.altitude) == (470000000, 80000000, 500000)
    _, [version] = call(tel, R.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES)
    assert version.get_type() == "AUTOPILOT_VERSION"
    assert call(tel, R.MAV_CMD_REQUEST_MESSAGE, 9999) == (R.MAV_RESULT_UNSUPPORTED, [])
    assert call(tel, R.MAV_CMD_REQUEST_MESSAGE, NAN) == (R.MAV_RESULT_UNSUPPORTED, [])


def test_streams_wait_for_sensor_data_then_send_what_is_due():
    node = StandInNode()
    tel = NodeTelemetry(node)
    tel.send_due(0)
    assert node.sent == []                          # no sensor data yet
    node.sensors.stepped()
    tel.send_due(0)
    types = [m.get_type() for m in node.sent]
    assert "LOCAL_POSITION_NED" in types and "GLOBAL_POSITION_INT" in types
    local = next(m for m in node.sent if m.get_type() == "LOCAL_POSITION_NED")
    glob = next(m for m in node.sent if m.get_type() == "GLOBAL_POSITION_INT")
    assert local.time_boot_ms == glob.time_boot_ms and (local.x, local.y, local.z) == (1.0, -2.0, -3.0)
    node.sent.clear()
    tel.send_due(0)
    assert node.sent == []                          # nothing twice at the same time


def test_status_counts_the_link_errors_and_follows_the_sensor_watch():
    node = StandInNode()
    tel = NodeTelemetry(node)
    sys_status, ext = tel.status()
    assert sys_status.get_type() == "SYS_STATUS" and ext.get_type() == "EXTENDED_SYS_STATE"
    assert sys_status.errors_comm == 6
    assert sys_status.onboard_control_sensors_health & R.MAV_SYS_STATUS_SENSOR_3D_GYRO == 0
    node.sensors.stepped()
    assert tel.sys_status().onboard_control_sensors_health & R.MAV_SYS_STATUS_SENSOR_3D_GYRO
    node.plant_crashed = True
    assert tel.heartbeat().system_status == R.MAV_STATE_EMERGENCY
