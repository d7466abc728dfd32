"""A small scripted vehicle for the ground-station tests: one loopback UDP socket in a thread.

The autopilot (1/1) sends a HEARTBEAT every ``hb_period`` s (20 Hz; ``custom_mode``, ``armed``)
to the GCS port, or, without one, to whoever talked to it last, and with ``attitude`` an
ATTITUDE every 10 ms between them; it records every COMMAND_LONG and
COMMAND_INT and answers them, as the component addressed, from ``answers`` (command ->
(MAV_RESULT, STATUSTEXT or None); UNSUPPORTED otherwise; an accepted MAV_CMD_REQUEST_MESSAGE
of HEARTBEAT sends one after the ack), ignoring the first ``drop``; it
has a bytewise INT32 and a REAL32 parameter with bounds (a STATUSTEXT says why it refuses a
value). The plant (1/25, the same
socket) has REAL32 SIM_* parameters and reports SIM_HELD = SIM_HOLD_TICK at once. ``stream``
adds GLOBAL_POSITION_INT and LOCAL_POSITION_NED of one instant to every heartbeat.
"""
from __future__ import annotations

import math
import os
import socket
import struct
import threading
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

I32, F32 = mavlink2.MAV_PARAM_TYPE_INT32, mavlink2.MAV_PARAM_TYPE_REAL32
HOME = (47.397742, 8.545594)
LOCAL_NE = (30.0, -40.0)        # where it is, metres north / east of HOME
EARTH_RADIUS_M = 6371000.0      # PX4's local projection


def packed(msg, mav):
    """``msg`` as a receiver sees it: packed by ``mav`` (its ids, its next sequence number),
    then decoded (so the source ids and the buffer are set)."""
    buf = msg.pack(mav)
    mav.seq = (mav.seq + 1) & 0xFF
    return mavlink2.MAVLink(None).decode(bytearray(buf))


class FakeVehicle(threading.Thread):
    def __init__(self, gcs_port=None, answers=None, drop=0, stream=False, sysid=1, hb_period=0.05,
                 attitude=False):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.01)
        self.port = self.sock.getsockname()[1]
        self.gcs = ("127.0.0.1", gcs_port) if gcs_port else None
        self.follow = gcs_port is None   # then: answer whoever talked last
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.plant_mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=25)
        self.parser = mavlink2.MAVLink(None)
        self.answers = answers or {}
        self.drop = drop
        self.stream = stream
        self.hb_period = hb_period
        self.heartbeats_sent = 0
        self.attitude = attitude
        self.custom_mode = 0
        self.armed = False
        self.commands = []
        self.params = {"SYS_FAILURE_EN": [I32, 0, 0, 1], "MIS_TAKEOFF_ALT": [F32, 2.5, 0.5, 100.0]}
        # the plant's wind parameters at their defaults, and bounds it refuses beyond (as the
        # plant does: the value in force is echoed unchanged)
        self.plant_params = {k: 0.0 for k in ("SIM_WIND_FX", "SIM_WIND_FY", "SIM_WIND_FZ", "SIM_WIND_T_ON",
                                              "SIM_WIND_T_OFF", "SIM_WIND_FORM", "SIM_WIND_AMP",
                                              "SIM_WIND_TURB")}
        self.plant_bounds = {}      # name -> (lo, hi)
        self.stop = False

    def send(self, msg, mav=None):
        if self.gcs is not None:
            mav = mav or self.mav
            self.sock.sendto(msg.pack(mav), self.gcs)
            mav.seq = (mav.seq + 1) & 0xFF

    def _value(self, name):
        typ, v, _, _ = self.params[name]
        wire = struct.unpack("<f", struct.pack("<i", int(v)))[0] if typ == I32 else v
        index = list(self.params).index(name)
        self.send(self.mav.param_value_encode(name.encode(), wire, typ, len(self.params), index))

    def _plant_value(self, name):
        names = sorted(self.plant_params)
        self.send(self.plant_mav.param_value_encode(name.encode(), self.plant_params[name], F32, len(names),
                                                    names.index(name)), self.plant_mav)

    def _heartbeat(self):
        base = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base |= mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
        self.send(self.mav.heartbeat_encode(2, 12, base, self.custom_mode, 3))
        self.heartbeats_sent += 1
        if self.stream:
            lat = HOME[0] + math.degrees(LOCAL_NE[0] / EARTH_RADIUS_M)
            lon = HOME[1] + math.degrees(LOCAL_NE[1] / (EARTH_RADIUS_M * math.cos(math.radians(HOME[0]))))
            self.send(self.mav.global_position_int_encode(1000, round(lat * 1e7), round(lon * 1e7), 490000,
                                                          2000, 0, 0, 0, 0))
            self.send(self.mav.local_position_ned_encode(1000, LOCAL_NE[0], LOCAL_NE[1], -2.0, 0, 0, 0))

    def _command(self, m):
        self.commands.append(m)
        if len(self.commands) <= self.drop:
            return
        result, text = self.answers.get(m.command, (mavlink2.MAV_RESULT_UNSUPPORTED, None))
        mav = self.plant_mav if m.target_component == 25 else self.mav    # who was asked answers
        ack = mav.command_ack_encode(m.command, result, 0, 0, m.get_srcSystem(), m.get_srcComponent())
        self.send(ack, mav)
        for t in ([text] if isinstance(text, str) else text or ()):   # a text, or several in order
            self.send(mav.statustext_encode(4, t.encode()), mav)
        if (m.command == mavlink2.MAV_CMD_REQUEST_MESSAGE and result == mavlink2.MAV_RESULT_ACCEPTED
                and m.param1 == mavlink2.MAVLINK_MSG_ID_HEARTBEAT):
            self._heartbeat()

    def _param(self, m):
        t = m.get_type()
        if m.target_component == 25:
            if m.param_id in self.plant_params or t == "PARAM_SET":
                lo, hi = self.plant_bounds.get(m.param_id, (-math.inf, math.inf))
                if t == "PARAM_SET" and lo <= m.param_value <= hi:
                    self.plant_params[m.param_id] = m.param_value
                self._plant_value(m.param_id)
                if t == "PARAM_SET" and m.param_id == "SIM_HOLD_TICK":     # held there at once
                    held = int(m.param_value)
                    self.send(self.plant_mav.named_value_int_encode(0, b"SIM_HELD", held), self.plant_mav)
        elif t == "PARAM_REQUEST_READ":
            if m.param_id in self.params:
                self._value(m.param_id)
        elif m.param_id in self.params:
            p = self.params[m.param_id]
            v = struct.unpack("<i", struct.pack("<f", m.param_value))[0] if p[0] == I32 else m.param_value
            if p[2] <= v <= p[3]:
                p[1] = v
            else:
                self.send(self.mav.statustext_encode(4, f"{m.param_id}: {v:g} out of range".encode()))
            self._value(m.param_id)

    def run(self):
        next_hb = next_att = 0.0
        while not self.stop:
            now = time.monotonic()
            if now >= next_hb:
                next_hb = now + self.hb_period
                self._heartbeat()
            if self.attitude and now >= next_att:
                next_att = now + 0.01
                self.send(self.mav.attitude_encode(int(now * 1000) & 0xFFFFFFFF, 0, 0, 0, 0, 0, 0))
            try:
                data, addr = self.sock.recvfrom(4096)
            except (socket.timeout, OSError):
                continue
            if self.follow:
                self.gcs = addr
            for m in self.parser.parse_buffer(data) or []:
                t = m.get_type()
                if t in ("COMMAND_LONG", "COMMAND_INT"):
                    self._command(m)
                elif t in ("PARAM_REQUEST_READ", "PARAM_SET"):
                    self._param(m)

    def close(self):
        self.stop = True
        self.join(1.0)
        self.sock.close()
