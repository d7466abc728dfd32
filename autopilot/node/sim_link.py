"""The autopilot's simulator link (PX4's simulator port, 4560 + i): sensor sets in, one
HIL_ACTUATOR_CONTROLS out per sample, and the watch on the sensor data.

Each sensor datagram (ODOMETRY + 4 x RAW_RPM from the plant component (sysid, 25), see
``autopilot/wire.py``) is validated and decoded once (:meth:`SimLink.decode`); the node
steps the vehicle once and answers with :meth:`SimLink.answer`: time_usec of the sample,
``mode`` with the armed bit 128 while the control core is armed, ``flags`` with the
lockstep bit unless real time, packed by ``autopilot.wire.pack_actuator_datagram``. A
repeated sample (same time_usec) is answered again with the same bytes
(:meth:`SimLink.repeat`), not stepped again. Datagrams from any address but the plant's are
counted (``foreign``) and dropped; so are malformed sensor sets
(``bad_sensor_sets``). The link has its own MAVLink sequence (actuators, heartbeats and
commands to the plant), so the 500 Hz actuator stream leaves no gaps on the ground links.

:class:`SensorWatch` (pure) decides when the sensor data count as lost: nothing for
100 ms of simulation time, i.e. 0.1 s / ``speed`` of wall time. :class:`SpinWindow` (pure)
decides whether to poll the link after an answer.
"""

from __future__ import annotations

import numpy as np

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.datagram import new_parser, pack_next, parse_datagram
from ftsitl.mavlink.ports import PLANT_COMPID
from ftsitl.node import udp_socket

from ..wire import (
    ACTUATOR_DATAGRAM_MAX,
    N_WIRE_SENSORS,
    decode_sensors_into,
    encode_actuators_into,
    pack_actuator_datagram,
    sensors_from_messages,
    unpack_sensor_datagram,
)

SENSOR_TIMEOUT_SIM_S = 0.1
"""Sensor data are lost after this much simulation time without a sample."""
RCVBUF_BYTES = 1 << 20
_ODOMETRY = mavlink2.MAVLINK_MSG_ID_ODOMETRY
_RAW_RPM = mavlink2.MAVLINK_MSG_ID_RAW_RPM
_ZEROS12 = [0.0] * 12


def starts_sensor_set(data) -> bool:
    """A datagram that begins with a MAVLink 2 ODOMETRY frame (id 331 = 0x00014B)."""
    return len(data) > 10 and data[0] == 0xFD and data[7] == 0x4B and data[8] == 0x01 and data[9] == 0


class SpinWindow:
    """Whether polling the simulator link after an answer pays (wall s, monotonic).

    Polling ``spin_s`` after an answer (instead of sleeping in ``select``) saves the wake-up
    latency when the next sample comes within that window, as in unpaced lockstep (the plant
    steps in about 0.1 ms). Paced (1x: a sample every 2 ms) the poll finds nothing and burns
    the CPU: so it is done only when the previous sample came within ``spin_s`` of the
    answer before it. It starts off; one fast sample turns it on.
    """

    def __init__(self, spin_s: float):
        self.spin_s = max(0.0, float(spin_s))
        self.answered = None      # wall s of the last answer
        self.pays = False

    def sample(self, now: float) -> None:
        """A sensor sample arrived at ``now``."""
        self.pays = self.answered is not None and now - self.answered <= self.spin_s

    def answer(self, now: float) -> float:
        """The sample was answered at ``now``: returns until when to poll (``now``: not at all)."""
        self.answered = now
        return now + self.spin_s if self.pays else now


class SensorWatch:
    """Health of the sensor data (pure; ``now`` is wall time, monotonic s). ``timeout_s``:
    wall seconds without a sample that make the data lost."""

    def __init__(self, timeout_s: float):
        self.timeout_s = float(timeout_s)
        self.have = False       # a sample has been stepped
        self.lost = False
        self.last_heard = 0.0   # wall s of the last sample (stepped or repeated)

    @property
    def ok(self) -> bool:
        return self.have and not self.lost

    def heard(self, now: float) -> None:
        self.last_heard = now

    def stepped(self) -> str | None:
        """A sample was stepped: "connected" (the first ever), "back" (after a loss) or None."""
        if self.have and not self.lost:   # (the hot path: no property call)
            return None
        first = not self.have
        self.have = True
        self.lost = False
        return "connected" if first else "back"

    def deadline(self) -> float:
        """Wall time when the data will count as lost (inf while not watching)."""
        return self.last_heard + self.timeout_s if self.ok else float("inf")

    def check(self, now: float) -> float | None:
        """The gap (wall s) when the data are lost at ``now`` (once per loss), else None."""
        if not self.ok or now - self.last_heard < self.timeout_s:
            return None
        self.lost = True
        return now - self.last_heard


class SimLink:
    """The simulator-link socket bound to (host, port) (port 0: any free one); the plant is
    expected at ``plant_addr``; ``stats`` is the node's counter dict."""

    def __init__(self, host: str, port: int, plant_addr: tuple, sysid: int, compid: int,
                 lockstep: bool, w_max: float, stats: dict):
        self.host = host
        self.port = int(port)
        self.plant_addr = plant_addr
        self.sysid = sysid
        self.compid = compid
        self.w_max = w_max        # MDL_W_MAX, rad/s: the actuator scale
        self.stats = stats
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)   # this link's sequence
        self.flags = mavlink2.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP if lockstep else 0
        self.last_usec = -1       # time_usec of the last stepped sample
        self.meas_wire = np.empty(N_WIRE_SENSORS, dtype=np.float32)
        self._controls = np.zeros(4, dtype=np.float32)
        self._act_buf = np.zeros(ACTUATOR_DATAGRAM_MAX, dtype=np.uint8)
        self._last_act = None     # bytes of the last answer
        self.sock = None

    def warm_up(self) -> None:
        """Compile the wire kernels before the first sample."""
        decode_sensors_into(self.meas_wire, np.empty(16))
        unpack_sensor_datagram(np.zeros(1, dtype=np.uint8), self.sysid, PLANT_COMPID, self.meas_wire)
        encode_actuators_into(np.zeros(4), self.w_max, self._controls)
        pack_actuator_datagram(self._controls, 0, self.flags, 0, 0, self.sysid, self.compid, self._act_buf)

    def open(self) -> None:
        self.sock = udp_socket(self.host, self.port, RCVBUF_BYTES)
        self.port = self.sock.getsockname()[1]
        self.parser = new_parser()

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()

    def recv(self):
        """(data, addr) of the next datagram; BlockingIOError when none is queued."""
        return self.sock.recvfrom(4096)

    def send(self, buf, addr=None) -> None:
        try:   # best effort, like ftsitl.node.send_to (inline: once per control step)
            self.sock.sendto(buf, self.plant_addr if addr is None else addr)
        except OSError:
            pass

    def send_msg(self, msg) -> None:
        """Pack ``msg`` on this link's sequence and send it to the plant."""
        self.send(pack_next(msg, self.mav))

    def decode(self, data, addr):
        """One datagram from ``addr`` -> (time_usec of a valid sensor set or None, the other
        messages). A valid set is decoded into :attr:`meas_wire`: the plant's usual datagram
        by :func:`autopilot.wire.unpack_sensor_datagram`, anything else by pymavlink."""
        stats = self.stats
        stats["datagrams"] += 1
        if addr != self.plant_addr:
            stats["foreign"] += 1     # only the plant talks on the simulator link
            return None, ()
        t_usec = unpack_sensor_datagram(np.frombuffer(data, dtype=np.uint8), self.sysid, PLANT_COMPID,
                                        self.meas_wire)
        if t_usec >= 0:
            return int(t_usec), ()
        msgs = parse_datagram(self.parser, data, stats)
        if not msgs:
            return None, ()
        first = msgs[0]
        if first.id != _ODOMETRY:
            return None, msgs
        rpms = msgs[1:5]
        if len(rpms) != 4 or any(r.id != _RAW_RPM for r in rpms) \
                or first.get_srcSystem() != self.sysid or first.get_srcComponent() != PLANT_COMPID \
                or sensors_from_messages(first, rpms, self.meas_wire) is None:
            stats["bad_sensor_sets"] += 1
            return None, ()
        return first.time_usec, msgs[5:]

    def measurements(self) -> np.ndarray:
        """The last decoded sensor set as the autopilot's 16 measurements (a new array)."""
        meas = np.empty(16)
        decode_sensors_into(self.meas_wire, meas)
        return meas

    def repeat(self, t_usec: int, addr) -> bool:
        """A repeated sample (same time_usec as the last stepped one) is answered again with
        the same message; returns whether it was one."""
        if t_usec != self.last_usec or self._last_act is None:
            return False
        self.stats["sensor_repeats"] += 1
        self.send(self._last_act, addr)
        return True

    def answer(self, t_usec: int, w, armed: bool, addr) -> None:
        """HIL_ACTUATOR_CONTROLS for the sample at ``t_usec``: rotor speeds ``w`` (rad/s)
        scaled by :attr:`w_max`, the armed bit, the lockstep flag."""
        controls = self._controls
        encode_actuators_into(w, self.w_max, controls)
        mav = self.mav
        mode = mavlink2.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0
        if mav.signing.sign_outgoing:   # never set on this link today; pymavlink signs
            buf = mav.hil_actuator_controls_encode(t_usec, controls.tolist() + _ZEROS12, mode,
                                                   self.flags).pack(mav)
        else:
            n = pack_actuator_datagram(controls, t_usec, self.flags, mode, mav.seq, self.sysid,
                                       self.compid, self._act_buf)
            buf = self._act_buf[:n].tobytes()
        mav.seq = (mav.seq + 1) & 0xFF
        self.send(buf, addr)
        self._last_act = buf
