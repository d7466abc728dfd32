"""The autopilot node's telemetry: what each stream sends, bound to the node's live state,
and the message services the command handler hands to it.

The messages themselves are built by :mod:`autopilot.gcs.telemetry`; when they are due is
:class:`~autopilot.node.streams.StreamScheduler`'s (simulation clock). HEARTBEAT is paced by
the wall clock (1 Hz, the node's schedule), and so are SYS_STATUS / EXTENDED_SYS_STATE while
no sensor data arrive (simulation time stands still then).

Services (COMMAND_LONG / COMMAND_INT, answered to the requester):

* MAV_CMD_SET_MESSAGE_INTERVAL (511): param1 message id, param2 interval in simulation us
  (0 default, -1 off); HEARTBEAT is fixed (DENIED), messages not streamed are UNSUPPORTED,
  non-finite params DENIED.
* MAV_CMD_GET_MESSAGE_INTERVAL (510): answers MESSAGE_INTERVAL (HEARTBEAT 1 000 000 us).
* MAV_CMD_REQUEST_MESSAGE (512): one of any telemetry message, HEARTBEAT, AUTOPILOT_VERSION
  or HOME_POSITION, to the requester; MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES (520) too.
"""

from __future__ import annotations

import math

from ftsitl.mavlink import mavlink2

from ..gcs import telemetry as tm
from .streams import StreamScheduler

R = mavlink2
HEARTBEAT_INTERVAL_US = 1_000_000
PAIRED_STREAMS = (R.MAVLINK_MSG_ID_LOCAL_POSITION_NED, R.MAVLINK_MSG_ID_GLOBAL_POSITION_INT)


class NodeTelemetry:
    """Telemetry of the :class:`~autopilot.node.process.AutopilotNode` ``node``: reads its
    ``ap``, ``mav``, ``sysid``, ``home``, ``last_meas``, ``sensors``, ``plant_crashed``,
    ``stats`` and ``sim.last_usec``; sends with its ``broadcast_all`` (the messages due together at once)."""

    def __init__(self, node):
        self.node = node
        n = node
        self.scheduler = StreamScheduler(tm.DEFAULT_RATES_HZ, paired=PAIRED_STREAMS,
                                         fixed={R.MAVLINK_MSG_ID_HEARTBEAT: HEARTBEAT_INTERVAL_US})
        self.builders = {
            R.MAVLINK_MSG_ID_SYS_STATUS: lambda: [self.sys_status()],
            R.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: lambda: [tm.extended_sys_state(n.mav, n.ap, n.last_meas)],
            R.MAVLINK_MSG_ID_ATTITUDE: lambda: [tm.attitude(n.mav, self.time_boot_ms(), n.last_meas)],
            R.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
                lambda: [tm.attitude_quaternion(n.mav, self.time_boot_ms(), n.last_meas)],
            R.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
                lambda: [tm.local_position_ned(n.mav, self.time_boot_ms(), n.last_meas)],
            R.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
                lambda: [tm.global_position_int(n.mav, self.time_boot_ms(), n.last_meas, n.home)],
            R.MAVLINK_MSG_ID_HOME_POSITION: lambda: [self.home_position()],
            R.MAVLINK_MSG_ID_BATTERY_STATUS: lambda: [tm.battery_status(n.mav)],
            R.MAVLINK_MSG_ID_RAW_RPM: lambda: tm.raw_rpm(n.mav, n.last_meas),
            R.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: lambda: tm.fdd_state(n.mav, self.time_boot_ms(), n.ap),
            R.MAVLINK_MSG_ID_MISSION_CURRENT: lambda: [tm.mission_current(n.mav, n.ap.nav)],
        }
        self.one_shot = {
            R.MAVLINK_MSG_ID_HEARTBEAT: lambda: [self.heartbeat()],
            R.MAVLINK_MSG_ID_AUTOPILOT_VERSION: lambda: [tm.autopilot_version(n.mav, n.sysid)],
        }

    # ------------------------------------------------------------------ messages
    def time_boot_ms(self) -> int:
        return int(self.node.ap.time * 1000) & 0xFFFFFFFF

    def heartbeat(self):
        n = self.node
        return tm.heartbeat(n.mav, n.ap, n.sensors.have, n.sensors.lost, n.plant_crashed)

    def sys_status(self):
        n = self.node
        s = n.stats
        return tm.sys_status(n.mav, n.ap, n.sensors.ok,
                             errors_comm=s["bad_datagrams"] + s["bad_frames"] + s["truncated"])

    def status(self) -> list:
        """SYS_STATUS and EXTENDED_SYS_STATE, sent on changes and by the wall clock."""
        n = self.node
        return [self.sys_status(), tm.extended_sys_state(n.mav, n.ap, n.last_meas)]

    def home_position(self):
        n = self.node
        return tm.home_position(n.mav, n.home, n.ap.tick * 2000)

    def send_due(self, t_usec: int) -> None:
        """Broadcast the streams due at simulation time ``t_usec`` (and only those)."""
        if not self.node.sensors.have:
            return
        msgs = []
        for mid in self.scheduler.due(t_usec):
            msgs.extend(self.builders[mid]())
        if msgs:
            self.node.broadcast_all(msgs)

    # ------------------------------------------------------------------ services
    def services(self) -> dict:
        """{command: fn(msg) -> (MAV_RESULT, [messages for the requester])}."""
        return {R.MAV_CMD_SET_MESSAGE_INTERVAL: self._set_interval,
                R.MAV_CMD_GET_MESSAGE_INTERVAL: self._get_interval,
                R.MAV_CMD_REQUEST_MESSAGE: self._request_message,
                R.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                    lambda m: (R.MAV_RESULT_ACCEPTED, [tm.autopilot_version(self.node.mav, self.node.sysid)])}

    def _set_interval(self, m):
        if not math.isfinite(m.param1) or not math.isfinite(m.param2):
            return R.MAV_RESULT_DENIED, []
        result = self.scheduler.set_interval(int(m.param1), m.param2, self.node.sim.last_usec)
        if result == R.MAV_RESULT_ACCEPTED:
            self.node.say(f"message {int(m.param1)} interval {m.param2:g} us (sim time)")
        return result, []

    def _get_interval(self, m):
        mid = int(m.param1) if math.isfinite(m.param1) else -1
        return R.MAV_RESULT_ACCEPTED, [self.node.mav.message_interval_encode(
            max(0, mid) & 0xFFFF, self.scheduler.interval_us(mid))]

    def _request_message(self, m):
        mid = int(m.param1) if math.isfinite(m.param1) else -1
        build = self.builders.get(mid) or self.one_shot.get(mid)
        if build is None:
            return R.MAV_RESULT_UNSUPPORTED, []
        return R.MAV_RESULT_ACCEPTED, build()
