"""The autopilot process: :class:`AutopilotNode` runs the loop that ties the simulator link,
the ground-station links, the router, the telemetry and the failsafes together (the rules
are in the package docstring, :mod:`autopilot.node`).

Loop: read the simulator link first (after an answer poll it ``spin_us``, yielding the CPU,
while samples come that fast: :class:`.sim_link.SpinWindow`; then sleep in ``select`` on
every socket, at most 50 ms so signals and timers are seen);
when several sensor sets are queued only the newest is stepped (the others are counted as
``stale_samples``). Every 10 ms of wall time, and at once when a timer or a ground
station's datagram wakes the loop: drain the ground-station links (64 datagrams each at
most), the sensor-loss and data-link checks, the 1 Hz wall-clock heartbeat, the command and
mission protocol timers (not around every sample: at 500 Hz that would cost more than the
step; every 2 ms, as before round 10, it was about a sixth of the paced 1x loop's time under
cProfile).
"""

from __future__ import annotations

import os
import select
import sys
import time

import numpy as np

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.datagram import parse_datagram
from ftsitl.mavlink.ports import PLANT_COMPID, PLANT_PORT_BASE, SIM_PORT_BASE, check_instance, gcs_links
from ftsitl.mavlink.text import c_string, statustexts
from ftsitl.node import poller, run_report, wait_ms

from ..flight.datalink import DatalinkFailsafe
from ..flight.geofence import PositionLimits
from ..gcs import telemetry as tm
from ..gcs.commands import PLANT, REPLY, CommandHandler
from ..gcs.mission_bridge import nav_items, validator
from ..gcs.mission_server import BROADCAST, MissionServer
from ..gcs.param_server import ParamServer
from ..gcs.sim_param_proxy import SimParamProxy
from . import persist
from . import router as rt
from .flight_log import FlightLog
from .gcs_link import GCS_BATCH, GcsLink
from .saver import BackgroundSaver
from .security import NodeSecurity
from .sim_link import SENSOR_TIMEOUT_SIM_S, SensorWatch, SimLink, SpinWindow, starts_sensor_set
from .telemetry import NodeTelemetry
from .topics import ZENOH_PARAM_PREFIX, AutopilotTopics

HOUSEKEEPING_S = 0.01
"""Wall s between two housekeeping passes while the simulator link keeps the loop busy (a
ground station's datagram or a timer due wakes one at once)."""
MAX_WAIT_S = 0.05
_PARAM_MSGS = ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET")
RESUME_MIN_Z = 0.15
"""m above home: a vehicle found higher at start is in the air (COM_AIR_RESUME takes it over)."""
_FLIGHT_EVENTS = frozenset({"mode", "armed", "disarmed", "item_reached", "current", "mission_finished",
                            "landed", "resumed", "failsafe", "takeoff_done"})
_COUNTED_BROADCASTS = {mavlink2.MAVLINK_MSG_ID_STATUSTEXT: "sent_statustext",
                       mavlink2.MAVLINK_MSG_ID_MISSION_ITEM_REACHED: "sent_item_reached"}


class AutopilotNode:
    """One autopilot process around an :class:`autopilot.vehicle.Autopilot`."""

    def __init__(self, ap, *, instance: int = 0, host: str = "127.0.0.1", sim_port: int | None = None,
                 plant_port: int | None = None, gcs=None, speed: float = 1.0, lockstep: bool = True,
                 spin_us: float = 300.0, log=None, flight_log=None, zenoh=None):
        if not speed > 0:
            raise ValueError("--speed must be > 0")
        check_instance(instance)
        self.ap = ap
        self.params = ap.params
        self.instance = int(instance)
        self.sysid = self.instance + 1
        self.compid = mavlink2.MAV_COMP_ID_AUTOPILOT1
        self.host = host
        plant_addr = (host, PLANT_PORT_BASE + self.instance if plant_port is None else int(plant_port))
        self.gcs_spec = list(gcs_links(self.instance) if gcs is None else gcs)
        self.speed = float(speed)
        self.spin_s = max(0.0, float(spin_us)) * 1e-6
        self.log = log or sys.stderr
        self.stats = dict(datagrams=0, bad_datagrams=0, truncated=0, bad_frames=0, sensor_steps=0,
                          sensor_repeats=0, bad_sensor_sets=0, foreign=0, not_for_us=0, unhandled=0,
                          forwarded_to_plant=0, forwarded_from_plant=0, sim_restarts=0, stale_samples=0,
                          handler_errors=0, rate_limited=0, plant_refused=0, resumed=0,
                          sent_statustext=0, sent_item_reached=0)
        self._stop = False
        self.mav = mavlink2.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)   # encoder
        self.sim = SimLink(host, SIM_PORT_BASE + self.instance if sim_port is None else int(sim_port),
                           plant_addr, self.sysid, self.compid, lockstep, self.params.get("MDL_W_MAX"),
                           self.stats)
        self.sensors = SensorWatch(SENSOR_TIMEOUT_SIM_S / self.speed)
        self.router = rt.Router(self.sysid, self.compid, PLANT_COMPID)
        self.datalink = DatalinkFailsafe()
        self.telemetry = NodeTelemetry(self)
        self.links: list = []
        self.last_meas = np.zeros(16)
        self.plant_crashed = False
        self._flight_log_path = flight_log
        self._flight_log = None
        self.commands = None
        self.security = NodeSecurity(self)
        self._resume_pending = False
        self._saved_flight = None
        self._flight_dirty = False
        self._refresh_config()
        self.topics = AutopilotTopics.open(zenoh, self.sysid, ap, lambda: self.last_meas,
                                           self.stats) if zenoh else None

    def stop(self, *_):
        self._stop = True

    # ------------------------------------------------------------------ running
    def warm_up(self) -> None:
        """Compile the numba kernels (a throwaway Autopilot steps once) before the links open,
        so the first sample is not answered seconds late."""
        from ..vehicle import Autopilot

        Autopilot(type(self.params)()).step(np.zeros(16))
        self.sim.warm_up()

    def run(self) -> dict:
        self.warm_up()
        self.sim.open()
        self.links = [GcsLink(self.host, loc, (self.host, rem) if rem else None, self.sysid, self.compid)
                      for rem, loc in self.gcs_spec]
        self.security.sign_links()
        self.commands = CommandHandler(self.mav, self.ap, self.params, self._position, sysid=self.sysid,
                                       compid=self.compid, plant=(self.sysid, PLANT_COMPID),
                                       services=self.telemetry.services(), home=self.home)
        self.saver = BackgroundSaver(self.params, self.say)
        self.param_server = ParamServer(self.mav, self.params, self._params_committed, saver=self.saver)
        self.sim_params = SimParamProxy(self.mav, self.sysid, PLANT_COMPID, self.params.index)
        self.missions = MissionServer(self.sysid, self.compid, on_mission_changed=self._mission_changed,
                                      on_set_current=self._mission_set_current,
                                      validate=validator(lambda: PositionLimits.from_params(self.params.get),
                                                         lambda: self.home))
        self._restore()
        gcs_txt = ", ".join(f"{ln.local[1]}->{ln.remote[1] if ln.remote else '?'}" for ln in self.links)
        self.say(f"sysid {self.sysid} compid {self.compid}; simulator link udp {self.host}:{self.sim.port} "
                 f"(plant expected at {self.sim.plant_addr[1]}); ground-station links {gcs_txt}; "
                 f"speed {self.speed:g}")
        with run_report("autopilot_stats", self.stats, self.log):
            try:
                if self._flight_log_path:
                    self._flight_log = FlightLog(self._flight_log_path)
                self._loop()
            finally:
                if self._flight_log:
                    self._flight_log.close()
                if self.topics is not None:
                    self.topics.close()
                self.sim.close()
                for ln in self.links:
                    ln.close()
                self.stats.update({f"cmd_{k}": v for k, v in self.commands.counts.items()})
                self.stats.update(self.security.report())
                self.stats["param_commits"] = self.param_server.commits
                self.stats["peers_refused"] = sum(ln.peers.refused for ln in self.links)
                self.security.save_clock()
                self.saver.close()
                self.stats["param_file_failures"] = self.saver.failures
        return self.stats

    def _restore(self):
        """The mission and flight state saved with the parameters (see :mod:`.persist`)."""
        items, why = persist.load_mission(self.params)
        if why:
            self.say(why)
        if items:
            self.missions.restore(items)
            try:
                self.ap.set_mission(nav_items(items, self.home))
                self.say(f"saved mission of {len(items)} items restored")
            except ValueError as e:
                self.say(f"saved mission not usable: {e}")
        self._saved_flight = persist.load_flight(self.params)
        self._resume_pending = not self.ap.armed


    def _loop(self):
        now = time.monotonic()
        self._schedule = [[1.0, now, self._send_heartbeat]]   # wall clock; telemetry runs on sim time
        self._timers_due = now   # the earliest of the schedule's times (kept by _housekeeping)
        self._next_housekeeping = now
        sim = self.sim
        poll = poller(sim.sock, *(ln.sock for ln in self.links))   # (fd, events) of the ready
        sim_poll = poller(sim.sock)
        sim_fd = sim.sock.fileno()
        sim_ready = [(sim_fd, select.POLLIN)]
        spin_end = now
        spin = SpinWindow(self.spin_s)
        queued = True   # whether the simulator socket may hold a datagram (False: a look found none)
        while not self._stop:
            if queued:
                try:
                    data, addr = sim.recv()
                except BlockingIOError:
                    queued = False
                except OSError:
                    continue
            if not queued:   # look, do not read: an empty read raises (ftsitl.node.poller)
                now = time.monotonic()
                if now < spin_end:
                    os.sched_yield()   # let the other side run if it shares this core
                    queued = bool(sim_poll(0))
                    continue
                if now >= self._next_housekeeping:
                    self._housekeeping(now)
                timeout = self._next_due(now) - now
                try:
                    ready = poll(wait_ms(min(timeout, MAX_WAIT_S)))
                except InterruptedError:
                    ready = ()
                now = time.monotonic()
                if ready != sim_ready or now >= self._next_housekeeping:
                    self._housekeeping(now)   # a timer or a ground station, or due
                queued = any(fd == sim_fd for fd, _ in ready)
                continue
            sample = starts_sensor_set(data)
            if sample:
                spin.sample(time.monotonic())
            while starts_sensor_set(data):   # step only the newest of queued samples
                if not sim_poll(0):
                    queued = False
                    break
                try:
                    nxt, nxt_addr = sim.recv()
                except (BlockingIOError, OSError):
                    break
                if nxt_addr == addr and starts_sensor_set(nxt):
                    self.stats["stale_samples"] += 1
                else:
                    self._on_sim(data, addr)
                data, addr = nxt, nxt_addr
            self._on_sim(data, addr)
            now = time.monotonic()
            if sample:
                spin_end = spin.answer(now)
            if now >= self._next_housekeeping:
                self._housekeeping(now)

    def _next_due(self, now):
        return min(self._timers_due, self.sensors.deadline())

    def _housekeeping(self, now):
        self._next_housekeeping = now + HOUSEKEEPING_S
        for ln in self.links:
            self._drain_gcs(ln)
        gap = self.sensors.check(now)
        if gap is not None:
            gap_ms = gap * self.speed * 1000
            self.say(f"sensor data lost: nothing from the simulator for {gap_ms:.0f} ms sim time")
            self.text(mavlink2.MAV_SEVERITY_CRITICAL, f"Sensor data lost: no simulator data {gap_ms:.0f} ms")
            self._send_status()
            self._send_heartbeat()
        change = self.datalink.check(now)
        if change is not None:
            self.say(change.log)
            self.text(mavlink2.MAV_SEVERITY_CRITICAL, change.text)
            self.ap.nav.failsafe(change.action, change.reason)
        for item in self._schedule:
            if now >= item[1]:
                item[1] = max(item[1] + item[0], now)
                item[2]()
        self._timers_due = min(item[1] for item in self._schedule)
        for out in self.commands.tick(now):
            self._deliver(out, None)
        for out in self.missions.tick(now):
            self._send_mission(out)
        for requester, msg in self.param_server.tick(now):
            requester[0].send_msg(msg, requester[1])
        if self._flight_dirty:
            self._flight_dirty = False
            if self.params.path is not None:
                persist.save_flight(self.params, self.ap.nav.snapshot(), save=False)
                self.saver.request()

    # ------------------------------------------------------------------ simulator link
    def _on_sim(self, data, addr):
        t_usec, msgs = self.sim.decode(data, addr)
        if t_usec is not None:
            self._on_sample(t_usec, addr)
        for m in msgs:
            self._from_plant(m)

    def _on_sample(self, t_usec, addr):
        now = time.monotonic()
        sim = self.sim
        self.sensors.heard(now)
        if sim.repeat(t_usec, addr):
            return
        if t_usec < sim.last_usec:
            self.stats["sim_restarts"] += 1
            self.say(f"simulator time went back ({sim.last_usec} -> {t_usec} us): simulator restarted")
            self.text(mavlink2.MAV_SEVERITY_WARNING, "Simulator restarted (its time went back)")
            self.plant_crashed = False
            self.ap.crashed = None          # the simulator started again: the vehicle is whole
            self.telemetry.scheduler.restart(t_usec)
            if self.security.key is not None:
                self.security.provision_plant()
            if self.topics is not None:
                self.topics.restart(t_usec)
        sim.last_usec = t_usec
        meas = sim.measurements()
        ap = self.ap
        if self._resume_pending:
            self._resume_pending = False
            self._maybe_resume(meas)
        w = ap.step(meas)
        self.last_meas = meas
        if self._flight_log is not None:
            self._flight_log.write(t_usec, ap.core.tel)
        sim.answer(t_usec, w, ap.core.armed, addr)
        if self.topics is not None:   # after the answer: the lockstep never waits on zenoh
            self.topics.publish(t_usec)
        self.stats["sensor_steps"] += 1
        back = self.sensors.stepped()
        if back is not None:
            self._sensors_back(back == "connected")
        if ap.events:
            self._on_events(ap.pop_events())
        if t_usec >= self.telemetry.scheduler.next_due:
            self.telemetry.send_due(t_usec)

    def _maybe_resume(self, meas):
        """The first sample after start: a vehicle in the air is taken over (COM_AIR_RESUME)."""
        if self.ap.armed or self.params.get("COM_AIR_RESUME") != 1 or not meas[2] > RESUME_MIN_Z:
            return
        self.ap.resume_airborne(meas, self._saved_flight)
        self.stats["resumed"] += 1
        self.say(f"the vehicle is in the air at z = {meas[2]:.2f} m: taken over, mode {self.ap.mode.value}")

    def _on_events(self, events):
        for sev, text in tm.event_texts(events):
            self.say(text)
            self.text(sev, text)
        progress = False
        for ev in events:
            if ev[0] in _FLIGHT_EVENTS:
                self._flight_dirty = True
            if ev[0] == "item_reached":
                self.broadcast(self.mav.mission_item_reached_encode(ev[1]))
                progress = True
            elif ev[0] in ("current", "mission_finished"):
                progress = True
        if progress:
            self.broadcast(tm.mission_current(self.mav, self.ap.nav))

    def _sensors_back(self, first: bool):
        text = "Sensor data: simulator connected" if first else "Sensor data back"
        self.say(text)
        self.text(mavlink2.MAV_SEVERITY_NOTICE if first else mavlink2.MAV_SEVERITY_WARNING, text)
        self._send_status()
        if first:   # home is known from now on (PX4 sends HOME_POSITION when home is set)
            self.broadcast(self.telemetry.home_position())
        if self.security.key is not None:
            self.security.provision_plant()   # a (re)started plant learns the key again

    def _from_plant(self, m):
        decision, route = self.router.from_plant(m)
        if decision == rt.PLANT_ACK:
            for out in self.commands.on_plant_ack(m):
                self._deliver(out, None)
            return
        if decision == rt.FOR_US:
            return   # other answers meant for us (none expected)
        if m.id == mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_INT and m.value and not self.plant_crashed \
                and c_string(m.name) == "SIM_CRASH":
            self.plant_crashed = True
            self.ap.on_crash("the plant reports a crash")
            self.say("the plant reports a crash")
            self._send_status()
            self._send_heartbeat()
        if m.get_type() == "PARAM_VALUE":
            for (ln, addr), msg in self.sim_params.answer(m, len(self.params.specs), time.monotonic()):
                ln.send_msg(msg, addr)
        buf = m.get_msgbuf()
        self.stats["forwarded_from_plant"] += 1
        if route is not None:
            route[0].send(buf, route[1])
        else:
            for ln in self.links:
                ln.broadcast(buf)

    # ------------------------------------------------------------------ ground-station links
    def _drain_gcs(self, ln):
        for _ in range(GCS_BATCH):
            if not ln.look(0):   # nothing queued: no read that raises (ftsitl.node.poller)
                return
            try:
                data, addr = ln.recv()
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
                    self.say(f"{m.get_type()} from {addr[0]}:{addr[1]} dropped: {type(e).__name__}: {e}")

    def _on_gcs(self, m, ln, addr):
        now = time.monotonic()
        verdict = self.security.admit(m, addr, now)
        if verdict is None:
            return   # over its budget, unsigned, wrongly signed, replayed or not a listed sysid
        ln.peers.heard(addr, now, self.security.trusted(m, verdict))
        decision = self.router.from_gcs(m, ln, addr)
        if decision == rt.TO_PLANT:
            why = rt.plant_refusal(m, self.params.get("SYS_FAILURE_EN") == 1,
                                   flying=self.ap.armed and not self.ap.crashed)
            if why is not None:
                self._refuse_for_plant(m, ln, addr, why)
                return
            self.security.authority.note_control(m, addr)
            self.stats["forwarded_to_plant"] += 1
            self.sim.send(m.get_msgbuf())
            return
        if decision == rt.NOT_FOR_US:
            self.stats["not_for_us"] += 1
            return
        t = m.get_type()
        requester = (ln, addr)
        if t in ("COMMAND_LONG", "COMMAND_INT"):
            for out in self.commands.handle(m, requester, now):
                self._deliver(out, requester)
        elif t in _PARAM_MSGS and self.sim_params.wants(m) is not None:
            self._sim_param_for_plant(m, ln, addr, now)
        elif t in _PARAM_MSGS:
            for msg in self.param_server.handle(m, now, requester):
                ln.send_msg(msg, addr)
        elif t.startswith("MISSION_"):
            for out in self.missions.handle(m, now):
                self._send_mission(out)
        elif t == "SET_POSITION_TARGET_LOCAL_NED":
            for out in self.commands.handle_setpoint(m):
                self._deliver(out, requester)
        elif t == "HEARTBEAT":
            if self.security.authority.serves(m, verdict, addr):
                change = self.datalink.heartbeat(now)
                if change is not None:
                    self.say(change.log)
                    self.text(mavlink2.MAV_SEVERITY_INFO, change.text)
        elif t == "SETUP_SIGNING":
            text = self.security.setup_signing(m)
            self.say(f"{text} (from {addr[0]}:{addr[1]})")
            for msg in statustexts(self.mav, mavlink2.MAV_SEVERITY_NOTICE, text.capitalize()):
                ln.send_msg(msg, addr)
        else:
            self.stats["unhandled"] += 1
            return
        self.security.authority.note_control(m, addr)

    def _sim_param_for_plant(self, m, ln, addr, now):
        """A SIM_* parameter asked of this component: to the plant, as if addressed to it
        (the same gate), the answer back from here too (gcs/sim_param_proxy.py)."""
        why = rt.plant_refusal(m, self.params.get("SYS_FAILURE_EN") == 1)
        if why is not None:
            self.sim_params.expect(c_string(m.param_id), (ln, addr), now)   # the value in force comes back
            self._refuse_for_plant(m, ln, addr, why)
            return
        self.security.authority.note_control(m, addr)
        self.stats["forwarded_to_plant"] += 1
        self.sim.send_msg(self.sim_params.request(m, (ln, addr), now))

    def _refuse_for_plant(self, m, ln, addr, why):
        """A message for the plant that may not pass: dropped, the sender told why."""
        self.stats["plant_refused"] += 1
        self.say(f"{m.get_type()} for the plant from {addr[0]}:{addr[1]} refused: {why}")
        if m.get_type() in ("COMMAND_LONG", "COMMAND_INT"):
            ack = self.mav.command_ack_encode(m.command, mavlink2.MAV_RESULT_DENIED, 0, 0,
                                              m.get_srcSystem(), m.get_srcComponent())
            ln.mav.srcComponent = PLANT_COMPID   # the router answers for the component it guards
            try:
                ln.send_msg(ack, addr)
            finally:
                ln.mav.srcComponent = self.compid
        for msg in statustexts(self.mav, mavlink2.MAV_SEVERITY_WARNING, f"Plant: {why}"):
            ln.send_msg(msg, addr)
        if m.get_type() == "PARAM_SET":   # the value in force comes back instead (the refusal's echo)
            name = c_string(m.param_id).encode()
            self.sim.send_msg(self.mav.param_request_read_encode(self.sysid, PLANT_COMPID, name, -1))

    def _deliver(self, out, requester):
        if out.dest == PLANT:
            self.sim.send_msg(out.msg)
        elif out.dest == REPLY:
            if requester is not None:
                requester[0].send_msg(out.msg, requester[1])
        else:
            out.dest[0].send_msg(out.msg, out.dest[1])

    def _send_mission(self, out):
        if out.dest == BROADCAST:
            self.broadcast(out.msg)
            return
        route = self.router.route(out.dest)
        if route is not None:
            route[0].send_msg(out.msg, route[1])

    def _mission_changed(self, items):
        if self.params.path is not None:
            persist.save_mission(self.params, items, save=False)
            self.saver.request()
        try:
            self.ap.set_mission(nav_items(items, self.home))
            self.say(f"mission of {len(items)} items accepted")
        except ValueError as e:
            self.say(f"mission not usable: {e}")
            self.text(mavlink2.MAV_SEVERITY_WARNING, f"Mission: {e}")

    def _mission_set_current(self, seq):
        try:
            self.ap.nav.set_current(seq)
        except Exception as e:   # CommandDenied: out of range
            self.text(mavlink2.MAV_SEVERITY_WARNING, f"Mission: {e}")

    # ------------------------------------------------------------------ sending
    def broadcast(self, msg):
        """``msg`` to every ground station, packed on each link's own sequence. The node's own
        account of what it said: ``sent_statustext`` / ``sent_item_reached`` count the
        STATUSTEXT (chunks) and MISSION_ITEM_REACHED broadcast (each to every link)."""
        counted = _COUNTED_BROADCASTS.get(msg.get_msgId())   # (STATUSTEXT has a field `id`)
        if counted is not None:
            self.stats[counted] += 1
        for ln in self.links:
            ln.broadcast_msg(msg)

    def broadcast_all(self, msgs):
        """Messages due together (telemetry streams) to every ground station, in as few
        datagrams as they fit in on each link (:meth:`GcsLink.broadcast_msgs`)."""
        for ln in self.links:
            ln.broadcast_msgs(msgs)

    def text(self, severity, text):
        """STATUSTEXT to every ground station (chunked when longer than 50 bytes)."""
        for msg in tm.statustexts(self.mav, severity, text):
            self.broadcast(msg)
        if self.topics is not None:
            self.topics.log(severity, text)

    def _send_heartbeat(self):
        now = time.monotonic()
        for ln in self.links:
            ln.peers.expire(now)
        self.security.tick()
        hb = self.telemetry.heartbeat()
        self.broadcast(hb)
        self.sim.send_msg(hb)
        if not self.sensors.ok:
            self._send_status()       # simulation time stands still: wall-clock status

    def _send_status(self):
        for msg in self.telemetry.status():
            self.broadcast(msg)

    # ------------------------------------------------------------------ helpers
    def _position(self):
        m = self.last_meas
        return float(m[0]), float(m[1]), float(m[2])

    def _params_committed(self, changed: dict) -> float:
        """New parameter values in force: gains re-read (not for zenoh's ZEN_* alone, which only
        the topics read: a rate switched costs no gain refresh, 15-100 ms of this loop, nor
        the commit time credit that pays it); returns how long that took (wall s)."""
        t0 = time.perf_counter()
        self.say("param " + ", ".join(f"{name} = {value:g}" for name, value in changed.items()))
        if any(not name.startswith(ZENOH_PARAM_PREFIX) for name in changed):
            self.ap.refresh_params()
            self.sim.w_max = self.params.get("MDL_W_MAX")
            self._refresh_config()
        if self.topics is not None:
            self.topics.refresh_params()
        took = time.perf_counter() - t0
        self.stats["param_commit_max_s"] = round(max(self.stats.get("param_commit_max_s", 0.0), took), 4)
        return took

    def _refresh_config(self):
        g = self.params.get
        self.home = (g("HOME_LAT"), g("HOME_LON"), g("HOME_ALT"))
        self.datalink.configure(g("COM_DL_LOSS_T"), int(g("NAV_DLL_ACT")))
        self.security.configure()
        if self.commands is not None:
            self.commands.home = self.home

    def say(self, text: str):
        print(f"autopilot[{self.instance}]: {text}", file=self.log, flush=True)
