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
SET (``gcs/param_server.py``), the mission protocol (``gcs/mission_server.py``; items are
checked by ``gcs/mission_bridge.validator``, an accepted upload becomes the navigator's
mission through ``gcs/mission_bridge.py``; MISSION_CURRENT and MISSION_ITEM_REACHED follow its
progress), SET_POSITION_TARGET_LOCAL_NED. Telemetry: ``gcs/telemetry.py``.

Sequence numbers: one MAVLink sequence per link, as PX4 keeps one per channel: the simulator
link (HIL_ACTUATOR_CONTROLS, heartbeats and commands to the plant) and each ground-station
link count on their own, so a ground station sees no gaps from the 500 Hz actuator stream.
Messages forwarded between the plant and the ground stations keep their own sequence.

Telemetry clock: the streams of ``gcs/telemetry.py`` are scheduled on the SIMULATION clock
(the ``time_usec`` of the sensor samples), checked after each answered sample, and only the
messages that are due are encoded; in lockstep at 15x real time a ground station gets the same
samples per simulated second as at 1x. HEARTBEAT is paced by the wall clock (1 Hz), and so are
SYS_STATUS / EXTENDED_SYS_STATE while no sensor data arrive (simulation time stands still).
MAV_CMD_SET_MESSAGE_INTERVAL (511) sets a stream's interval in simulation microseconds (0 =
default, -1 = off; HEARTBEAT is fixed: DENIED; messages not streamed: UNSUPPORTED), for every
ground-station link at once; MAV_CMD_GET_MESSAGE_INTERVAL (510) answers MESSAGE_INTERVAL;
MAV_CMD_REQUEST_MESSAGE (512) sends one of any telemetry message, AUTOPILOT_VERSION or
HOME_POSITION to the requester (MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 520, too).

Home: HOME_LAT / HOME_LON / HOME_ALT (parameters) are the global position of the local
origin, used for GLOBAL_POSITION_INT, HOME_POSITION, missions in global frames and
DO_REPOSITION.

Ground-station link loss: once a GCS HEARTBEAT (type MAV_TYPE_GCS) has been heard, no GCS
HEARTBEAT on any ground link for COM_DL_LOSS_T seconds of WALL time (ground stations pace their
heartbeats by the wall clock, so this does not scale with ``--speed``) is a link loss:
STATUSTEXT CRITICAL and, when flying, the action NAV_DLL_ACT (0 none, the default as in PX4;
1 hold; 2 return and land (RTL); 3 land here). A heartbeat back is reported ("regained"); the
mode is not changed back. After a rotor loss COM_FT_ACT picks continue / hold / land
(``flight/navigator.py``).

Plant crash: the plant announces a crash with NAMED_VALUE_INT "SIM_CRASH" = 1 (and a
STATUSTEXT, both forwarded to the ground stations); from then on this node's HEARTBEAT says
MAV_STATE_EMERGENCY, until the simulator restarts.

Flight log (``--log FILE``): one raw little-endian float64 row per control step, written
before the answer is sent: [sample time s, the control core's telemetry vector
``core.tel`` (T_N values, layout ``core.T_*``, named by ``core.telemetry_columns``)] under the
self-describing header of :mod:`ftsitl.mavlink.logs`, whose ``read_log`` reads it.

Sensor loss: with no sensor datagram for 100 ms of simulation time -- wall time times
``--speed`` (default 1; in lockstep the wall clock scaled by the same factor) -- the node
sends STATUSTEXT (CRITICAL) and a SYS_STATUS with the sensor health bits cleared, keeps
serving the ground stations, and reports the recovery when data return.

Bad input on any socket is counted and dropped (``parse_datagram``); on SIGINT/SIGTERM the
node stops and prints one JSON line of counters on stderr.
"""

from __future__ import annotations

import json
import math
import os
import select
import socket
import sys
import time

import numpy as np

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.datagram import new_parser, pack_next, parse_datagram
from ftsitl.mavlink.logs import open_log
from ftsitl.mavlink.ports import (GCS_DEFAULTS, PLANT_COMPID, PLANT_PORT_BASE, SIM_PORT_BASE,
                                  check_instance)
from ftsitl.mavlink.text import c_string

from .core import T_N, telemetry_columns  # noqa: E402
from .gcs import telemetry as tm  # noqa: E402
from .gcs.commands import PLANT, REPLY, CommandHandler  # noqa: E402
from .gcs.mission_bridge import nav_items, validator  # noqa: E402
from .gcs.mission_server import BROADCAST, MissionServer  # noqa: E402
from .gcs.param_server import ParamServer  # noqa: E402
from .wire import (N_WIRE_SENSORS, decode_sensors_into, encode_actuators_into, sensors_from_messages)  # noqa: E402

SENSOR_TIMEOUT_SIM_S = 0.1
HOUSEKEEPING_S = 0.002
MAX_WAIT_S = 0.05
PEER_TTL_S = 10.0
MAX_PEERS = 8
GCS_BATCH = 64
_HEARTBEAT_ID = mavlink2.MAVLINK_MSG_ID_HEARTBEAT
_ZEROS12 = [0.0] * 12
_ODOMETRY = mavlink2.MAVLINK_MSG_ID_ODOMETRY
_RAW_RPM = mavlink2.MAVLINK_MSG_ID_RAW_RPM


def _starts_sensor_set(data) -> bool:
    """A datagram that begins with a MAVLink 2 ODOMETRY frame (id 331 = 0x00014B)."""
    return len(data) > 10 and data[0] == 0xFD and data[7] == 0x4B and data[8] == 0x01 and data[9] == 0


class GcsLink:
    """One ground-station UDP socket, its default remote and the peers heard on it."""

    def __init__(self, host: str, local_port: int, remote: tuple | None, sysid: int = 1, compid: int = 1):
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)   # this link's sequence
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, local_port))
        self.sock.setblocking(False)
        self.local = self.sock.getsockname()
        self.remote = remote
        self.peers: dict = {}
        self.parser = new_parser()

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
        check_instance(instance)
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
                          forwarded_to_plant=0, forwarded_from_plant=0, sim_restarts=0, stale_samples=0,
                          handler_errors=0)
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
        self._plant_crashed = False
        self._gcs_heard = None        # wall time of the last GCS HEARTBEAT
        self._dl_lost = False
        self._refresh_config()
        self._init_streams()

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
        self.mav = mavlink2.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)   # encoder
        self.sim_mav = mavlink2.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)  # sim link seq
        self.sim = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sim.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sim.bind((self.host, self.sim_port))
        self.sim.setblocking(False)
        self.sim_port = self.sim.getsockname()[1]
        self.sim_parser = new_parser()
        self.links = [GcsLink(self.host, loc, (self.host, rem) if rem else None, self.sysid, self.compid)
                      for rem, loc in self.gcs_spec]
        services = {mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL: self._svc_set_interval,
                    mavlink2.MAV_CMD_GET_MESSAGE_INTERVAL: self._svc_get_interval,
                    mavlink2.MAV_CMD_REQUEST_MESSAGE: self._svc_request_message,
                    mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                        lambda m: (mavlink2.MAV_RESULT_ACCEPTED, [tm.autopilot_version(self.mav, self.sysid)])}
        self.commands = CommandHandler(self.mav, self.ap, self.params, self._position, sysid=self.sysid,
                                       compid=self.compid, plant=(self.sysid, PLANT_COMPID),
                                       services=services, home=self.home)
        self.param_server = ParamServer(self.mav, self.params, self._param_changed)
        self.missions = MissionServer(self.sysid, self.compid, on_mission_changed=self._mission_changed,
                                      on_set_current=self._mission_set_current,
                                      validate=validator(lambda: self._alt_max, lambda: self.home))
        if self._flight_log_path:
            self._flight_log = open_log(self._flight_log_path, "flight", ["t"] + telemetry_columns())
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
        self._schedule = [[1.0, now, self._send_heartbeat]]   # wall clock; telemetry runs on sim time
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
            self._text(mavlink2.MAV_SEVERITY_CRITICAL, f"Sensor data lost: no simulator data {gap * 1000:.0f} ms")
            self._send_status()
            self._send_heartbeat()
        self._check_datalink(now)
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
            self._text(mavlink2.MAV_SEVERITY_WARNING, "Simulator restarted (its time went back)")
            self._plant_crashed = False
            self._restart_streams(t_usec)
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
        sim_mav = self.sim_mav
        buf = sim_mav.hil_actuator_controls_encode(t_usec, self._controls.tolist() + _ZEROS12, mode,
                                                   self._flags).pack(sim_mav)
        sim_mav.seq = (sim_mav.seq + 1) & 0xFF
        self._sim_send(buf, addr)
        self._last_act = buf
        self.stats["sensor_steps"] += 1
        if not self._have_sensors or self._sensors_lost:
            self._sensors_back(now)
        if ap.events:
            self._on_events(ap.pop_events())
        if t_usec >= self._tel_due:
            self._telemetry(t_usec)

    def _on_events(self, events):
        for sev, text in tm.event_texts(events):
            self._say(text)
            self._text(sev, text)
        progress = False
        for ev in events:
            if ev[0] == "item_reached":
                self._broadcast(self.mav.mission_item_reached_encode(ev[1]))
                progress = True
            elif ev[0] in ("current", "mission_finished"):
                progress = True
        if progress:
            self._broadcast(tm.mission_current(self.mav, self.ap.nav))

    def _sensors_back(self, now):
        first = not self._have_sensors
        self._have_sensors = True
        self._sensors_lost = False
        text = "Sensor data: simulator connected" if first else "Sensor data back"
        self._say(text)
        self._text(mavlink2.MAV_SEVERITY_NOTICE if first else mavlink2.MAV_SEVERITY_WARNING, text)
        self._send_status()
        if first:   # home is known from now on (PX4 sends HOME_POSITION when home is set)
            self._broadcast(tm.home_position(self.mav, self.home, self.ap.tick * 2000))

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
        if m.id == mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_INT and m.value and not self._plant_crashed \
                and c_string(m.name) == "SIM_CRASH":
            self._plant_crashed = True
            self._say("the plant reports a crash")
            self._send_status()
            self._send_heartbeat()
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
                try:
                    self._on_gcs(m, ln, addr)
                except Exception as e:   # no ground-station message may stop the node
                    self.stats["handler_errors"] += 1
                    self._say(f"{m.get_type()} from {addr[0]}:{addr[1]} dropped: {type(e).__name__}: {e}")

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
        elif t == "HEARTBEAT":
            if m.type == mavlink2.MAV_TYPE_GCS:
                self._gcs_heard = now
                if self._dl_lost:
                    self._dl_lost = False
                    self._say("ground-station link regained")
                    self._text(mavlink2.MAV_SEVERITY_INFO, "Data link regained")
        else:
            self.stats["unhandled"] += 1

    def _deliver(self, out, requester):
        if out.dest == PLANT:
            self._sim_send(pack_next(out.msg, self.sim_mav), self.plant_addr)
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
            self.ap.set_mission(nav_items(items, self.home))
            self._say(f"mission of {len(items)} items accepted")
        except ValueError as e:
            self._say(f"mission not usable: {e}")
            self._text(mavlink2.MAV_SEVERITY_WARNING, f"Mission: {e}")

    def _mission_set_current(self, seq):
        try:
            self.ap.nav.set_current(seq)
        except Exception as e:   # CommandDenied: out of range
            self._text(mavlink2.MAV_SEVERITY_WARNING, f"Mission: {e}")

    def _send_to(self, msg, requester):
        ln, addr = requester
        ln.send(pack_next(msg, ln.mav), addr)

    def _broadcast(self, msg):
        for ln in self.links:
            ln.broadcast(pack_next(msg, ln.mav))

    def _text(self, severity, text):
        """STATUSTEXT to every ground station (chunked when longer than 50 bytes)."""
        for msg in tm.statustexts(self.mav, severity, text):
            self._broadcast(msg)

    # ------------------------------------------------------------------ telemetry
    def _time_boot_ms(self) -> int:
        return int(self.ap.time * 1000) & 0xFFFFFFFF

    def _init_streams(self):
        """Telemetry streams on the simulation clock: msg id -> [interval us (0 = off), next due us]."""
        R = mavlink2
        self._builders = {
            R.MAVLINK_MSG_ID_SYS_STATUS: lambda: [self._sys_status()],
            R.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: lambda: [tm.extended_sys_state(self.mav, self.ap, self._last_meas)],
            R.MAVLINK_MSG_ID_ATTITUDE: lambda: [tm.attitude(self.mav, self._time_boot_ms(), self._last_meas)],
            R.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
                lambda: [tm.attitude_quaternion(self.mav, self._time_boot_ms(), self._last_meas)],
            R.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
                lambda: [tm.local_position_ned(self.mav, self._time_boot_ms(), self._last_meas)],
            R.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
                lambda: [tm.global_position_int(self.mav, self._time_boot_ms(), self._last_meas, self.home)],
            R.MAVLINK_MSG_ID_HOME_POSITION: lambda: [tm.home_position(self.mav, self.home, self.ap.tick * 2000)],
            R.MAVLINK_MSG_ID_BATTERY_STATUS: lambda: [tm.battery_status(self.mav)],
            R.MAVLINK_MSG_ID_RAW_RPM: lambda: tm.raw_rpm(self.mav, self._last_meas),
            R.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: lambda: tm.fdd_state(self.mav, self._time_boot_ms(), self.ap),
            R.MAVLINK_MSG_ID_MISSION_CURRENT: lambda: [tm.mission_current(self.mav, self.ap.nav)],
        }
        self._one_shot = {
            R.MAVLINK_MSG_ID_HEARTBEAT: lambda: [self._heartbeat_msg()],
            R.MAVLINK_MSG_ID_AUTOPILOT_VERSION: lambda: [tm.autopilot_version(self.mav, self.sysid)],
        }
        self._streams = {}
        for k, (mid, hz) in enumerate(tm.DEFAULT_RATES_HZ.items()):
            interval = int(round(1e6 / hz)) if hz > 0 else 0
            # staggered phases (a few ticks apart) so no one sample pays for every stream; the two
            # position messages share theirs (same time_boot_ms: a client can pair them)
            phase = 0 if mid in (R.MAVLINK_MSG_ID_LOCAL_POSITION_NED, R.MAVLINK_MSG_ID_GLOBAL_POSITION_INT) \
                else (k + 1) * 3 * 2000
            self._streams[mid] = [interval, phase % interval if interval else 0]
        self._update_due()

    def _update_due(self):
        dues = [s[1] for s in self._streams.values() if s[0] > 0]
        self._tel_due = min(dues) if dues else float("inf")

    def _restart_streams(self, t_usec):
        for s in self._streams.values():
            s[1] = t_usec
        self._update_due()

    def _telemetry(self, t_usec):
        """Send the streams due at simulation time t_usec (and only those)."""
        if not self._have_sensors:
            return
        for mid, s in self._streams.items():
            interval = s[0]
            if interval and t_usec >= s[1]:
                s[1] += interval
                if s[1] <= t_usec:        # far behind (restart, rate change): no burst
                    s[1] = t_usec + interval
                for msg in self._builders[mid]():
                    self._broadcast(msg)
        self._update_due()

    def _set_interval(self, mid: int, interval_us: float) -> int:
        """SET_MESSAGE_INTERVAL semantics; returns a MAV_RESULT."""
        if mid == _HEARTBEAT_ID:
            return mavlink2.MAV_RESULT_DENIED      # 1 Hz wall, fixed: clients rely on it
        if mid not in self._streams:
            return mavlink2.MAV_RESULT_UNSUPPORTED
        if interval_us == 0:
            hz = tm.DEFAULT_RATES_HZ[mid]
            interval = int(round(1e6 / hz)) if hz > 0 else 0
        elif interval_us == -1:
            interval = 0
        elif interval_us > 0:
            interval = max(2000, int(round(interval_us)))   # at most one per control tick
        else:
            return mavlink2.MAV_RESULT_DENIED
        s = self._streams[mid]
        s[0] = interval
        s[1] = self._last_usec if self._last_usec > 0 else 0
        self._update_due()
        return mavlink2.MAV_RESULT_ACCEPTED

    def _svc_set_interval(self, m):
        if not math.isfinite(m.param1) or not math.isfinite(m.param2):
            return mavlink2.MAV_RESULT_DENIED, []
        result = self._set_interval(int(m.param1), m.param2)
        if result == mavlink2.MAV_RESULT_ACCEPTED:
            self._say(f"message {int(m.param1)} interval {m.param2:g} us (sim time)")
        return result, []

    def _svc_get_interval(self, m):
        mid = int(m.param1) if math.isfinite(m.param1) else -1
        if mid == _HEARTBEAT_ID:
            return mavlink2.MAV_RESULT_ACCEPTED, [self.mav.message_interval_encode(mid, 1000000)]
        s = self._streams.get(mid)
        if s is None:
            return mavlink2.MAV_RESULT_ACCEPTED, [self.mav.message_interval_encode(max(0, mid) & 0xFFFF, 0)]
        return mavlink2.MAV_RESULT_ACCEPTED, [self.mav.message_interval_encode(mid, s[0] if s[0] else -1)]

    def _svc_request_message(self, m):
        mid = int(m.param1) if math.isfinite(m.param1) else -1
        build = self._builders.get(mid) or self._one_shot.get(mid)
        if build is None:
            return mavlink2.MAV_RESULT_UNSUPPORTED, []
        return mavlink2.MAV_RESULT_ACCEPTED, build()

    def _heartbeat_msg(self):
        return tm.heartbeat(self.mav, self.ap, self._have_sensors, self._sensors_lost, self._plant_crashed)

    def _send_heartbeat(self):
        now = time.monotonic()
        for ln in self.links:
            for addr, seen in list(ln.peers.items()):
                if now - seen > PEER_TTL_S:
                    del ln.peers[addr]
        hb = self._heartbeat_msg()
        self._broadcast(hb)
        self._sim_send(pack_next(hb, self.sim_mav), self.plant_addr)
        if not self._have_sensors or self._sensors_lost:
            self._send_status()       # simulation time stands still: wall-clock status

    def _sys_status(self):
        ok = self._have_sensors and not self._sensors_lost
        s = self.stats
        return tm.sys_status(self.mav, self.ap, ok, errors_comm=s["bad_datagrams"] + s["bad_frames"] + s["truncated"])

    def _send_status(self):
        self._broadcast(self._sys_status())
        self._broadcast(tm.extended_sys_state(self.mav, self.ap, self._last_meas))

    # ------------------------------------------------------------------ failsafes
    def _check_datalink(self, now):
        if self._gcs_heard is None or self._dl_lost or now - self._gcs_heard < self._dl_loss_t:
            return
        self._dl_lost = True
        action = self._dl_action
        what = {0: "no action", 1: "hold", 2: "return", 3: "land"}.get(action, "?")
        self._say(f"ground-station link lost: no GCS heartbeat for {now - self._gcs_heard:.1f} s; "
                  f"NAV_DLL_ACT {action} ({what})")
        self._text(mavlink2.MAV_SEVERITY_CRITICAL,
                   f"Data link lost: no GCS heartbeat for {self._dl_loss_t:g} s, NAV_DLL_ACT {action} ({what})")
        self.ap.nav.failsafe(action, "data link lost")

    # ------------------------------------------------------------------ helpers
    def _position(self):
        m = self._last_meas
        return float(m[0]), float(m[1]), float(m[2])

    def _param_changed(self, name, value):
        self._say(f"param {name} = {value:g}")
        self.ap.refresh_params()
        self._w_max = self.params.get("MDL_W_MAX")
        self._refresh_config()

    def _refresh_config(self):
        g = self.params.get
        self.home = (g("HOME_LAT"), g("HOME_LON"), g("HOME_ALT"))
        self._alt_max = g("MIS_ALT_MAX")
        self._dl_loss_t = g("COM_DL_LOSS_T")
        self._dl_action = int(g("NAV_DLL_ACT"))
        if getattr(self, "commands", None) is not None:
            self.commands.home = self.home

    def _say(self, text: str):
        print(f"autopilot[{self.instance}]: {text}", file=self.log, flush=True)
