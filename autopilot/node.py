"""The autopilot as a MAVLink 2 process on UDP: ``autopilot run``.

Identity: sysid = instance + 1, compid 1 (MAV_COMP_ID_AUTOPILOT1), HEARTBEAT 1 Hz (wall
clock) as MAV_TYPE_QUADROTOR / MAV_AUTOPILOT_PX4 with PX4's custom modes (see
``gcs/telemetry.py``).

Links (instance i, all UDP on 127.0.0.1 by default):

* Simulator link: bound to 4560 + i (``--sim-port``; PX4's simulator port number). Each
  sensor datagram (ODOMETRY + 4 x RAW_RPM, see ``wire.py``) is decoded once, stepped once
  through :meth:`Autopilot.step` and answered with one HIL_ACTUATOR_CONTROLS (time_usec of
  the sample, ``mode`` with the armed bit 128 while the control core is armed, ``flags``
  lockstep bit set unless ``--realtime``) to the address it came from. A repeated sample
  (same time_usec) is answered again with the same message, not stepped again; a sample
  older than the last one means the simulator restarted (logged, STATUSTEXT) and is used.
  When several samples are queued (real time, autopilot slower than the sensor rate) only
  the newest is stepped; the others are counted as ``stale_samples``.
  The plant component is (i + 1, 25) at 127.0.0.1:(14560 + i) (``--plant-port``); datagrams
  on this link from any other address, and sensor sets from another sysid/compid, are
  counted and dropped.
* Ground-station links, like PX4 SITL: telemetry to 127.0.0.1:14550 from local port
  18570 + i, and to 127.0.0.1:(14540 + i) from local port 14580 + i; ``--gcs-port
  REMOTE[:LOCAL]`` (repeatable) replaces them (LOCAL 0 or left out = any free port). Every
  address that sends a valid MAVLink message on a link becomes a peer of that link (at most 8
  per link, dropped after 10 s of silence) and gets the telemetry too; answers go to the
  address a request came from.

Routing (MAVLink rules, one vehicle): a message on a ground-station link addressed to the
plant component (target (i + 1, 25)) is forwarded to the plant unchanged; the plant's
messages (other than sensor data and answers meant for the autopilot) are forwarded
unchanged to the link where their target was heard, or to every link when untargeted.
Broadcasts (target component 0) are handled here and NOT forwarded to the plant: it is a
simulation component reachable only by its address, and injection through the autopilot
must pass the SYS_FAILURE_EN check (``gcs/commands.py``).

Handled here: COMMAND_LONG / COMMAND_INT (``gcs/commands.py``), PARAM_REQUEST_LIST / READ /
SET (``gcs/param_server.py``), the mission protocol (``gcs/mission_server.py``; an accepted
upload becomes the navigator's mission through ``gcs/mission_bridge.py``; MISSION_CURRENT
and MISSION_ITEM_REACHED follow its progress), SET_POSITION_TARGET_LOCAL_NED. Telemetry:
``gcs/telemetry.py``.

Flight log (``--log FILE``): one raw little-endian float64 row per control step, written
before the answer is sent: [sample time s, the control core's telemetry vector
``core.tel`` (T_N values, layout ``core.T_*``)]; :func:`read_flight_log` reads it.

Sensor loss: with no sensor datagram for 100 ms of simulation time -- wall time times
``--speed`` (default 1; in lockstep the wall clock scaled by the same factor) -- the node
sends STATUSTEXT (CRITICAL) and a SYS_STATUS with the sensor health bits cleared, keeps
serving the ground stations, and reports the recovery when data return.

Bad input on any socket is counted and dropped (``parse_datagram``); on SIGINT/SIGTERM the
node stops and prints one JSON line of counters on stderr.
"""

from __future__ import annotations

import json
import os
import select
import socket
import sys
import time

import numpy as np

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from .gcs import telemetry as tm  # noqa: E402
from .core import T_N  # noqa: E402
from .gcs.commands import PLANT, REPLY, CommandHandler  # noqa: E402
from .gcs.mission_bridge import nav_items  # noqa: E402
from .gcs.mission_server import BROADCAST, MissionServer  # noqa: E402
from .gcs.param_server import ParamServer  # noqa: E402
from .wire import (N_WIRE_SENSORS, decode_sensors_into, encode_actuators_into,  # noqa: E402
                   sensors_from_messages)

SIM_PORT_BASE = 4560
PLANT_PORT_BASE = 14560
PLANT_COMPID = 25                         # MAV_COMP_ID_USER1, the plant's documented id
GCS_DEFAULTS = ((14550, 18570, False), (14540, 14580, True))   # remote, local base, remote + i?
SENSOR_TIMEOUT_SIM_S = 0.1
HOUSEKEEPING_S = 0.002
MAX_WAIT_S = 0.05
PEER_TTL_S = 10.0
MAX_PEERS = 8
GCS_BATCH = 64
_ZEROS12 = [0.0] * 12
_ODOMETRY = mavlink2.MAVLINK_MSG_ID_ODOMETRY
_RAW_RPM = mavlink2.MAVLINK_MSG_ID_RAW_RPM


def read_flight_log(path) -> np.ndarray:
    """The flight log as an (n, 1 + T_N) float64 array (a partly written last row is dropped)."""
    raw = np.fromfile(path, dtype="<f8")
    n = raw.size // (1 + T_N)
    return raw[: n * (1 + T_N)].reshape(n, 1 + T_N)


def parse_datagram(parser, data: bytes, stats: dict):
    """Decode one whole datagram with pymavlink; bad frames are counted and dropped.

    Returns the list of good messages. A partial frame left at the end is discarded so it
    cannot join the next datagram (UDP datagrams are self-contained)."""
    try:
        msgs = parser.parse_buffer(data) or []
    except Exception:   # pymavlink raises MAVError, struct.error, IndexError on garbage
        msgs = []
        stats["bad_datagrams"] += 1
    if parser.buf_len():
        stats["truncated"] += 1
        parser.buf = bytearray()
        parser.buf_index = 0
        parser.expected_length = mavlink2.HEADER_LEN_V1 + 2
    good = []
    for m in msgs:
        if m.get_type() == "BAD_DATA":
            stats["bad_frames"] += 1
        else:
            good.append(m)
    return good


def _starts_sensor_set(data) -> bool:
    """A datagram that begins with a MAVLink 2 ODOMETRY frame (id 331 = 0x00014B)."""
    return len(data) > 10 and data[0] == 0xFD and data[7] == 0x4B and data[8] == 0x01 and data[9] == 0


def _new_parser():
    p = mavlink2.MAVLink(None)
    p.robust_parsing = True
    return p


class GcsLink:
    """One ground-station UDP socket, its default remote and the peers heard on it."""

    def __init__(self, host: str, local_port: int, remote: tuple | None):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, local_port))
        self.sock.setblocking(False)
        self.local = self.sock.getsockname()
        self.remote = remote
        self.peers: dict = {}
        self.parser = _new_parser()

    def targets(self):
        if self.remote is not None and self.remote not in self.peers:
            yield self.remote
        yield from self.peers

    def send(self, buf: bytes, addr) -> None:
        try:
            self.sock.sendto(buf, addr)
        except OSError:
            pass   # nobody listening (ICMP refused) or buffer full: telemetry is best effort

    def broadcast(self, buf: bytes) -> None:
        for addr in list(self.targets()):
            self.send(buf, addr)


class AutopilotNode:
    """One autopilot process around an :class:`autopilot.vehicle.Autopilot`."""

    def __init__(self, ap, *, instance: int = 0, host: str = "127.0.0.1", sim_port: int | None = None,
                 plant_port: int | None = None, gcs=None, speed: float = 1.0, lockstep: bool = True,
                 spin_us: float = 300.0, log=None, flight_log=None):
        if not speed > 0:
            raise ValueError("--speed must be > 0")
        self.ap = ap
        self.params = ap.params
        self.instance = int(instance)
        self.sysid = self.instance + 1
        self.compid = mavlink2.MAV_COMP_ID_AUTOPILOT1
        self.host = host
        self.sim_port = SIM_PORT_BASE + self.instance if sim_port is None else int(sim_port)
        self.plant_addr = (host, PLANT_PORT_BASE + self.instance if plant_port is None else int(plant_port))
        if gcs is None:
            gcs = [(r + (self.instance if plus_i else 0), loc + self.instance) for r, loc, plus_i in GCS_DEFAULTS]
        self.gcs_spec = list(gcs)
        self.speed = float(speed)
        self.lockstep = bool(lockstep)
        self.spin_s = max(0.0, float(spin_us)) * 1e-6
        self.log = log or sys.stderr
        self.sensor_timeout = SENSOR_TIMEOUT_SIM_S / self.speed
        self.stats = dict(datagrams=0, bad_datagrams=0, truncated=0, bad_frames=0, sensor_steps=0,
                          sensor_repeats=0, bad_sensor_sets=0, foreign=0, not_for_us=0, unhandled=0,
                          forwarded_to_plant=0, forwarded_from_plant=0, sim_restarts=0, stale_samples=0)
        self._stop = False
        self._meas_wire = np.empty(N_WIRE_SENSORS, dtype=np.float32)
        self._controls = np.zeros(4, dtype=np.float32)
        self._w_max = self.params.get("MDL_W_MAX")
        self._flags = mavlink2.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP if self.lockstep else 0
        self._last_usec = -1
        self._last_act = None
        self._last_meas = np.zeros(16)
        self._have_sensors = False
        self._sensors_lost = False
        self._last_sensor_wall = 0.0
        self._routes: dict = {}    # (sysid, compid) -> (link, addr)
        self._flight_log_path = flight_log
        self._flight_log = None
        self._log_row = np.empty(1 + T_N)

    def stop(self, *_):
        self._stop = True

    # ------------------------------------------------------------------ running
    def warm_up(self) -> None:
        """Compile the numba kernels (a throwaway Autopilot steps once) before the links open,
        so the first sample is not answered seconds late."""
        from .vehicle import Autopilot

        Autopilot(type(self.params)()).step(np.zeros(16))
        decode_sensors_into(self._meas_wire, np.empty(16))
        encode_actuators_into(np.zeros(4), self._w_max, self._controls)

    def run(self) -> dict:
        self.warm_up()
        self.mav = mavlink2.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)
        self.sim = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sim.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sim.bind((self.host, self.sim_port))
        self.sim.setblocking(False)
        self.sim_port = self.sim.getsockname()[1]
        self.sim_parser = _new_parser()
        self.links = [GcsLink(self.host, loc, (self.host, rem) if rem else None) for rem, loc in self.gcs_spec]
        self.commands = CommandHandler(self.mav, self.ap, self.params, self._position, sysid=self.sysid,
                                       compid=self.compid, plant=(self.sysid, PLANT_COMPID))
        self.param_server = ParamServer(self.mav, self.params, self._param_changed)
        self.missions = MissionServer(self.sysid, self.compid, on_mission_changed=self._mission_changed,
                                      on_set_current=self._mission_set_current)
        if self._flight_log_path:
            self._flight_log = open(self._flight_log_path, "wb")
        gcs_txt = ", ".join(f"{ln.local[1]}->{ln.remote[1] if ln.remote else '?'}" for ln in self.links)
        self._say(f"sysid {self.sysid} compid {self.compid}; simulator link udp {self.host}:{self.sim_port} "
                  f"(plant expected at {self.plant_addr[1]}); ground-station links {gcs_txt}; "
                  f"speed {self.speed:g}")
        t0 = time.monotonic()
        try:
            self._loop()
        finally:
            if self._flight_log:
                self._flight_log.close()
            self.sim.close()
            for ln in self.links:
                ln.sock.close()
            self.stats["wall_s"] = round(time.monotonic() - t0, 3)
            self.stats.update({f"cmd_{k}": v for k, v in self.commands.counts.items()})
            print(json.dumps({"autopilot_stats": self.stats}), file=self.log, flush=True)
        return self.stats

    def _loop(self):
        now = time.monotonic()
        self._schedule = [[1.0, now, self._send_heartbeat], [1.0, now, self._send_status],
                          [0.05, now, self._send_attitude], [0.1, now, self._send_position],
                          [0.1, now, self._send_fdd]]
        self._next_housekeeping = now
        sim = self.sim
        socks = [sim] + [ln.sock for ln in self.links]
        spin_end = now
        while not self._stop:
            try:
                data, addr = sim.recvfrom(4096)
            except BlockingIOError:
                now = time.monotonic()
                if now < spin_end:
                    os.sched_yield()   # let the other side run if it shares this core
                    continue
                self._housekeeping(now)
                timeout = self._next_due(now) - now
                try:
                    select.select(socks, [], [], max(0.0, min(timeout, MAX_WAIT_S)))
                except InterruptedError:
                    pass
                self._housekeeping(time.monotonic())
                continue
            except OSError:
                continue
            while _starts_sensor_set(data):   # step only the newest of queued samples
                try:
                    nxt, nxt_addr = sim.recvfrom(4096)
                except (BlockingIOError, OSError):
                    break
                if nxt_addr == addr and _starts_sensor_set(nxt):
                    self.stats["stale_samples"] += 1
                else:
                    self._on_sim(data, addr)
                data, addr = nxt, nxt_addr
            self._on_sim(data, addr)
            now = time.monotonic()
            spin_end = now + self.spin_s
            if now >= self._next_housekeeping:
                self._housekeeping(now)

    def _next_due(self, now):
        due = min(s[1] for s in self._schedule)
        if self._have_sensors and not self._sensors_lost:
            due = min(due, self._last_sensor_wall + self.sensor_timeout)
        return due

    def _housekeeping(self, now):
        self._next_housekeeping = now + HOUSEKEEPING_S
        for ln in self.links:
            self._drain_gcs(ln)
        if self._have_sensors and not self._sensors_lost and now - self._last_sensor_wall >= self.sensor_timeout:
            self._sensors_lost = True
            gap = (now - self._last_sensor_wall) * self.speed
            self._say(f"sensor data lost: nothing from the simulator for {gap * 1000:.0f} ms sim time")
            self._broadcast(tm.statustext(self.mav, mavlink2.MAV_SEVERITY_CRITICAL,
                                          f"Sensor data lost: no simulator data {gap * 1000:.0f} ms"))
            self._send_status()
            self._send_heartbeat()
        for item in self._schedule:
            if now >= item[1]:
                item[1] = max(item[1] + item[0], now)
                item[2]()
        for out in self.commands.tick(now):
            self._deliver(out, None)
        for out in self.missions.tick(now):
            self._send_mission(out)

    # ------------------------------------------------------------------ simulator link
    def _on_sim(self, data, addr):
        stats = self.stats
        stats["datagrams"] += 1
        if addr != self.plant_addr:
            stats["foreign"] += 1     # only the plant talks on the simulator link
            return
        msgs = parse_datagram(self.sim_parser, data, stats)
        if not msgs:
            return
        first = msgs[0]
        if first.id == _ODOMETRY:
            rpms = msgs[1:5]
            if len(rpms) != 4 or any(r.id != _RAW_RPM for r in rpms) \
                    or first.get_srcSystem() != self.sysid or first.get_srcComponent() != PLANT_COMPID \
                    or sensors_from_messages(first, rpms, self._meas_wire) is None:
                stats["bad_sensor_sets"] += 1
                return
            self._on_sample(first.time_usec, addr)
            msgs = msgs[5:]
        for m in msgs:
            self._from_plant(m, addr)

    def _on_sample(self, t_usec, addr):
        now = time.monotonic()
        self._last_sensor_wall = now
        if t_usec == self._last_usec and self._last_act is not None:
            self.stats["sensor_repeats"] += 1
            self._sim_send(self._last_act, addr)
            return
        if t_usec < self._last_usec:
            self.stats["sim_restarts"] += 1
            self._say(f"simulator time went back ({self._last_usec} -> {t_usec} us): simulator restarted")
            self._broadcast(tm.statustext(self.mav, mavlink2.MAV_SEVERITY_WARNING,
                                          "Simulator restarted (its time went back)"))
        self._last_usec = t_usec
        meas = np.empty(16)
        decode_sensors_into(self._meas_wire, meas)
        ap = self.ap
        w = ap.step(meas)
        self._last_meas = meas
        if self._flight_log is not None:
            row = self._log_row
            row[0] = t_usec * 1e-6
            row[1:] = ap.core.tel
            self._flight_log.write(row.tobytes())
        encode_actuators_into(w, self._w_max, self._controls)
        mode = mavlink2.MAV_MODE_FLAG_SAFETY_ARMED if ap.core.armed else 0
        buf = self.mav.hil_actuator_controls_encode(t_usec, self._controls.tolist() + _ZEROS12, mode,
                                                    self._flags).pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        self._sim_send(buf, addr)
        self._last_act = buf
        self.stats["sensor_steps"] += 1
        if not self._have_sensors or self._sensors_lost:
            self._sensors_back(now)
        if ap.events:
            events = ap.pop_events()
            for sev, text in tm.event_texts(events):
                self._say(text)
                self._broadcast(tm.statustext(self.mav, sev, text))
            for ev in events:
                if ev[0] == "item_reached":
                    self._broadcast(self.mav.mission_item_reached_encode(ev[1]))
                elif ev[0] == "current":
                    self._broadcast(self.mav.mission_current_encode(ev[1]))

    def _sensors_back(self, now):
        first = not self._have_sensors
        self._have_sensors = True
        self._sensors_lost = False
        text = "Sensor data: simulator connected" if first else "Sensor data back"
        self._say(text)
        self._broadcast(tm.statustext(self.mav, mavlink2.MAV_SEVERITY_NOTICE if first
                                      else mavlink2.MAV_SEVERITY_WARNING, text))
        self._send_status()

    def _sim_send(self, buf, addr):
        try:
            self.sim.sendto(buf, addr)
        except OSError:
            pass

    def _from_plant(self, m, addr):
        ts = getattr(m, "target_system", None)
        tc = getattr(m, "target_component", None)
        if m.get_type() == "COMMAND_ACK" and ts == self.sysid and tc == self.compid:
            for out in self.commands.on_plant_ack(m):
                self._deliver(out, None)
            return
        if ts == self.sysid and tc == self.compid:
            return   # other answers meant for us (none expected)
        buf = m.get_msgbuf()
        self.stats["forwarded_from_plant"] += 1
        route = self._routes.get((ts, tc)) if ts else None
        if route is not None:
            route[0].send(buf, route[1])
        else:
            for ln in self.links:
                ln.broadcast(buf)

    # ------------------------------------------------------------------ ground-station links
    def _drain_gcs(self, ln):
        for _ in range(GCS_BATCH):
            try:
                data, addr = ln.sock.recvfrom(4096)
            except BlockingIOError:
                return
            except OSError:
                continue
            self.stats["datagrams"] += 1
            for m in parse_datagram(ln.parser, data, self.stats):
                self._on_gcs(m, ln, addr)

    def _on_gcs(self, m, ln, addr):
        now = time.monotonic()
        ln.peers[addr] = now
        if len(ln.peers) > MAX_PEERS:
            del ln.peers[min(ln.peers, key=ln.peers.get)]
        src = (m.get_srcSystem(), m.get_srcComponent())
        self._routes[src] = (ln, addr)
        if len(self._routes) > 64:
            self._routes.pop(next(iter(self._routes)))
        ts = getattr(m, "target_system", None)
        tc = getattr(m, "target_component", None)
        if ts == self.sysid and tc == PLANT_COMPID:
            self.stats["forwarded_to_plant"] += 1
            self._sim_send(m.get_msgbuf(), self.plant_addr)
            return
        if ts is not None and (ts not in (0, self.sysid) or tc not in (0, self.compid)):
            self.stats["not_for_us"] += 1
            return
        t = m.get_type()
        requester = (ln, addr)
        if t in ("COMMAND_LONG", "COMMAND_INT"):
            for out in self.commands.handle(m, requester, now):
                self._deliver(out, requester)
        elif t in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            for msg in self.param_server.handle(m):
                self._send_to(msg, requester)
        elif t.startswith("MISSION_"):
            for out in self.missions.handle(m, now):
                self._send_mission(out)
        elif t == "SET_POSITION_TARGET_LOCAL_NED":
            for out in self.commands.handle_setpoint(m):
                self._deliver(out, requester)
        elif t != "HEARTBEAT":
            self.stats["unhandled"] += 1

    def _deliver(self, out, requester):
        if out.dest == PLANT:
            buf = out.msg.pack(self.mav)
            self.mav.seq = (self.mav.seq + 1) & 0xFF
            self._sim_send(buf, self.plant_addr)
        elif out.dest == REPLY:
            if requester is not None:
                self._send_to(out.msg, requester)
        else:
            self._send_to(out.msg, out.dest)

    def _send_mission(self, out):
        if out.dest == BROADCAST:
            self._broadcast(out.msg)
            return
        route = self._routes.get(out.dest)
        if route is not None:
            self._send_to(out.msg, route)

    def _mission_changed(self, items):
        try:
            self.ap.set_mission(nav_items(items))
            self._say(f"mission of {len(items)} items accepted")
        except ValueError as e:
            self._say(f"mission not usable: {e}")
            self._broadcast(tm.statustext(self.mav, mavlink2.MAV_SEVERITY_WARNING, f"Mission: {e}"))

    def _mission_set_current(self, seq):
        try:
            self.ap.nav.set_current(seq)
        except Exception as e:   # CommandDenied: out of range
            self._broadcast(tm.statustext(self.mav, mavlink2.MAV_SEVERITY_WARNING, f"Mission: {e}"))

    def _send_to(self, msg, requester):
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        ln, addr = requester
        ln.send(buf, addr)

    def _broadcast(self, msg):
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        for ln in self.links:
            ln.broadcast(buf)

    # ------------------------------------------------------------------ telemetry
    def _time_boot_ms(self) -> int:
        return int(self.ap.time * 1000) & 0xFFFFFFFF

    def _send_heartbeat(self):
        now = time.monotonic()
        for ln in self.links:
            for addr, seen in list(ln.peers.items()):
                if now - seen > PEER_TTL_S:
                    del ln.peers[addr]
        hb = tm.heartbeat(self.mav, self.ap, self._have_sensors, self._sensors_lost)
        self._broadcast(hb)
        self._sim_send(hb.pack(self.mav), self.plant_addr)
        self.mav.seq = (self.mav.seq + 1) & 0xFF

    def _send_status(self):
        ok = self._have_sensors and not self._sensors_lost
        s = self.stats
        self._broadcast(tm.sys_status(self.mav, self.ap, ok,
                                      errors_comm=s["bad_datagrams"] + s["bad_frames"] + s["truncated"]))
        self._broadcast(tm.extended_sys_state(self.mav, self.ap, self._last_meas))

    def _send_attitude(self):
        if self._have_sensors:
            self._broadcast(tm.attitude(self.mav, self._time_boot_ms(), self._last_meas))

    def _send_position(self):
        if self._have_sensors:
            ms = self._time_boot_ms()
            self._broadcast(tm.local_position_ned(self.mav, ms, self._last_meas))
            self._broadcast(tm.global_position_int(self.mav, ms, self._last_meas))

    def _send_fdd(self):
        if self._have_sensors:
            for msg in tm.fdd_state(self.mav, self._time_boot_ms(), self.ap):
                self._broadcast(msg)

    # ------------------------------------------------------------------ helpers
    def _position(self):
        m = self._last_meas
        return float(m[0]), float(m[1]), float(m[2])

    def _param_changed(self, name, value):
        self._say(f"param {name} = {value:g}")
        self.ap.refresh_params()
        self._w_max = self.params.get("MDL_W_MAX")

    def _say(self, text: str):
        print(f"autopilot[{self.instance}]: {text}", file=self.log, flush=True)
