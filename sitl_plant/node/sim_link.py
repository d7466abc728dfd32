"""The plant's end of the simulator link: one sensor datagram per control tick to the
autopilot's simulator port, its HIL_ACTUATOR_CONTROLS back.

Sensor datagram (``sitl_plant/wire.py``): ODOMETRY + 4 x RAW_RPM, ``time_usec`` = tick x
2000 us (the simulation clock), packed by :func:`~sitl_plant.wire.pack_sensor_datagram` on
the link's own sequence (5 per datagram), so the other destinations see no gaps from the
500 Hz stream.

Actuators (:meth:`SensorLink.on_actuator_datagram`, the usual answer read without pymavlink;
:meth:`SensorLink.on_actuators` for what pymavlink parsed): only from the autopilot's address and sysid
(else ``foreign_actuators``); in lockstep only the answer to the tick being waited for
(else ``stale_actuators``), in real time the latest one is in force. The controls are
applied only with the armed bit (128) of ``mode`` set, else the rotors get 0
(:attr:`SensorLink.command`).
"""

from __future__ import annotations

import time

import numpy as np

from ftsitl.mavlink import mavlink2

from ..wire import (
    N_WIRE_SENSORS,
    SENSOR_DATAGRAM_MAX,
    decode_actuators_into,
    encode_sensors_into,
    pack_sensor_datagram,
    unpack_actuator_datagram,
)

TICK_US = 2000
"""Simulation us per control tick (500 Hz)."""


class SensorLink:
    """``ap_addr``: the autopilot's simulator port; ``w_max``: the airframe's rotor speed
    (rad/s) that scales the controls; ``stats``: the node's counters. The node sets
    :attr:`sock` (its one UDP socket) before the first send."""

    def __init__(self, ap_addr: tuple, sysid: int, compid: int, lockstep: bool, w_max: float, stats: dict):
        self.ap_addr = ap_addr
        self.sysid = sysid
        self.compid = compid
        self.lockstep = bool(lockstep)
        self.w_max = float(w_max)
        self.stats = stats
        self.sock = None
        # buffers of the hot path
        self._meas_wire = np.empty(N_WIRE_SENSORS, dtype=np.float32)
        self._dgram = np.zeros(SENSOR_DATAGRAM_MAX, dtype=np.uint8)
        self._dgram_view = memoryview(self._dgram)
        self._dgram_len = 0
        self._seq = 0
        self._controls = np.zeros(4, dtype=np.float32)
        self._wire_controls = np.zeros(4, dtype=np.float32)   # the fast reader's, before the checks
        self._mode_flags = np.zeros(2, dtype=np.int64)
        self._cmd = np.zeros(4)
        self._zero = np.zeros(4)
        self.armed = False
        self.want_usec = -1
        self.got = True           # nothing is awaited outside the node's wait for an answer
        self.sent_at = 0.0        # wall s of the last sensor send
        self.last_answer = None   # wall s of the last accepted actuator message

    @property
    def command(self) -> np.ndarray:
        """Rotor speed commands in force (rad/s): the last controls while armed, else 0."""
        return self._cmd if self.armed else self._zero

    def warm_up(self, meas) -> None:
        """Compile the wire kernels on a throwaway measurement before the socket opens."""
        encode_sensors_into(meas, self._meas_wire)
        pack_sensor_datagram(self._meas_wire, 0, 0, self.sysid, self.compid, self._dgram)
        decode_actuators_into(self._controls, self.w_max, self._cmd)
        unpack_actuator_datagram(np.zeros(1, dtype=np.uint8), self.sysid, self._wire_controls,
                                 self._mode_flags)

    def send_sample(self, meas, tick: int) -> None:
        """Pack the measurements ``meas`` (paper frame, 16) of ``tick`` and send them."""
        encode_sensors_into(meas, self._meas_wire)
        self._dgram_len = pack_sensor_datagram(self._meas_wire, tick * TICK_US, self._seq,
                                               self.sysid, self.compid, self._dgram)
        self._seq = (self._seq + 5) & 0xFF
        self.resend()

    def resend(self) -> None:
        """(Re)send the last sensor datagram (best effort, like ftsitl.node.send_to, inline:
        once per tick); :attr:`sent_at` is the wall time after it."""
        try:
            self.sock.sendto(self._dgram_view[: self._dgram_len], self.ap_addr)
        except OSError:
            pass
        self.stats["sensor_sends"] += 1
        self.sent_at = time.monotonic()

    def expect(self, tick: int) -> None:
        """Lockstep: from now on wait for the answer to ``tick``."""
        self.want_usec = tick * TICK_US
        self.got = False

    def on_actuators(self, m, from_ap: bool, now: float) -> bool:
        """A HIL_ACTUATOR_CONTROLS ``m`` (``from_ap``: from the autopilot's address) received
        at ``now``; returns whether it was taken."""
        if not from_ap or m.get_srcSystem() != self.sysid:
            self.stats["foreign_actuators"] += 1
            return False
        return self._take(m.time_usec, m.controls, m.mode, now)

    def on_actuator_datagram(self, data: bytes, now: float) -> bool | None:
        """A datagram from the autopilot's address received at ``now``: if it is the usual
        answer (one unsigned HIL_ACTUATOR_CONTROLS from this sysid, read by
        :func:`~sitl_plant.wire.unpack_actuator_datagram` without pymavlink), whether it was
        taken, as :meth:`on_actuators`; None if it is anything else (pymavlink's to parse)."""
        t_usec = unpack_actuator_datagram(np.frombuffer(data, dtype=np.uint8), self.sysid,
                                          self._wire_controls, self._mode_flags)
        if t_usec < 0:
            return None
        return self._take(t_usec, self._wire_controls, self._mode_flags[0], now)

    def _take(self, time_usec: int, c, mode: int, now: float) -> bool:
        if self.lockstep and (self.got or time_usec != self.want_usec):
            self.stats["stale_actuators"] += 1
            return False
        self.got = True
        controls = self._controls
        controls[0] = c[0]
        controls[1] = c[1]
        controls[2] = c[2]
        controls[3] = c[3]
        decode_actuators_into(controls, self.w_max, self._cmd)
        self.armed = bool(mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
        self.last_answer = now
        return True
