"""The plant as its own MAVLink 2 component on UDP: ``sitl-plant run``.

Identity and ports (instance i = ``--instance``, default 0):

* sysid = i + 1 (the vehicle's system), compid = 25 (MAV_COMP_ID_USER1: there is no
  simulator component id in common.xml). HEARTBEAT at 1 Hz (wall clock): MAV_TYPE_GENERIC,
  MAV_AUTOPILOT_INVALID, so ground stations do not take it for a second vehicle.
* One UDP socket bound to 127.0.0.1:(14560 + i) (``--port``). Sensor datagrams go from it
  to the autopilot's simulator port 127.0.0.1:(4560 + i) (``--autopilot-port``; PX4's
  simulator port number), whose HIL_ACTUATOR_CONTROLS come back to it. Ground stations may
  talk to the same socket directly (injection, parameters); so may the autopilot, which
  routes messages addressed to (i + 1, 25) here. Replies go to the address a request came
  from; HEARTBEAT, HIL_STATE_QUATERNION and hold notices go to every peer heard from in the
  last 10 s (at most 8).

Sensor link (see ``wire.py`` for the fields): one datagram per control tick (500 Hz sim
time, two 1 kHz physics steps per tick) with ODOMETRY + 4 x RAW_RPM; ``time_usec`` =
tick * 2000 is the simulation clock.

* Lockstep (``--lockstep``, the default): after sending tick k the plant waits for the
  HIL_ACTUATOR_CONTROLS whose ``time_usec`` is tick k's, then steps; other actuator
  messages are ignored. Unpaced by default; ``--speed F`` > 0 also paces it to F x real time.
* Real time (``--realtime``): ticks are paced to the wall clock times ``--speed`` (like
  PX4_SIM_SPEED_FACTOR, default 1); the latest actuator message in force is used. The
  clock starts with the first answer from the autopilot (tick 0 waits for it, as in lockstep).
* Controls are applied only with the armed bit (128) of ``mode`` set, else the rotors get 0.
* A silent autopilot: when no actuator answer comes for ``--ap-timeout`` s of wall time
  (default 0.5) the plant logs it on stderr, keeps serving its socket and (lockstep) re-sends the
  same sensor datagram every 0.1 s; it logs again and goes on when answers return. In real
  time it keeps stepping with the last command.

Commands (COMMAND_LONG or COMMAND_INT, addressed to (i + 1, 25), or component 0):
MAV_CMD_INJECT_FAILURE (420): param1 = FAILURE_UNIT_SYSTEM_MOTOR (101); param2 =
FAILURE_TYPE_OK (0, effectiveness 1), FAILURE_TYPE_OFF (1, effectiveness 0: the propeller is
lost) or FAILURE_TYPE_WRONG (4: partial, effectiveness = param4 in [0, 1]); param3 = rotor
1..4, 0 = all. Answered with COMMAND_ACK (ACCEPTED, DENIED for bad values, UNSUPPORTED for
other units/types/commands). Applied at once; to apply it at an exact tick, hold the plant
there first (SIM_HOLD_TICK). Parameters: PARAM_REQUEST_LIST / READ / SET -> PARAM_VALUE, the
SIM_* set of ``sim_params.py`` (all REAL32).

Hold: with SIM_HOLD_TICK = N (or ``--hold-tick N``) the plant stops before the sensor sample
of tick N, sends NAMED_VALUE_INT "SIM_HELD" = N to its ground-station peers (at once, again
every 0.5 s while held, and right after any SIM_HOLD_TICK write) and keeps serving; it goes on when SIM_HOLD_TICK changes. A scenario
runner uses this to apply commands and injections at exact ticks.

Timed events (``--events FILE``, see ``events.py``) are applied at exact ticks before the
sample. The ground truth can be logged (``--state-log FILE``): raw little-endian float64
rows of :data:`STATE_LOG_COLUMNS` = [t, x, y, z, vx, vy, vz, phi, theta, psi, p, q, r,
w1..w4 (true rotor speeds), wind force (deterministic form, N), disturbance torque (N m),
crashed (0/1)], paper frame, one per ``--state-log-every`` ticks, taken at the tick's time
before its sample, under the self-describing header of :mod:`ftsitl.mavlink.logs` (its
``read_log`` reads it back). A crash is logged on stderr and in
the final counters (``crashed``, ``crash_reason``).

Crash report: when the world crashes the plant sends STATUSTEXT (CRITICAL, "Plant: crashed:
REASON", MAVLink 2 chunks when longer than 50 bytes) and NAMED_VALUE_INT "SIM_CRASH" = 1 to the
autopilot (which forwards them to its ground stations) and to its own peers; from then on its
HEARTBEAT has system_status MAV_STATE_EMERGENCY and each one is followed by SIM_CRASH = 1.

Sequence numbers: one MAVLink sequence per link: the sensor stream to the autopilot has its own
(5 per datagram), and every other destination address (the autopilot's, each ground station)
has its own for the other messages, so a ground station sees no gaps from the 500 Hz sensors.

Bad input (random bytes, truncated frames, bad CRC, unknown ids, actuator messages from
anyone but the autopilot's address and sysid, messages for other components) is counted and
dropped. On
SIGINT/SIGTERM the node stops, flushes the log and prints one JSON line of counters on stderr.
"""

from __future__ import annotations

import json
import os
import select
import socket
import sys
import time

import numpy as np

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.datagram import new_parser, pack_next, parse_datagram
from ftsitl.mavlink.logs import open_log
from ftsitl.mavlink.ports import PLANT_COMPID, PLANT_PORT_BASE, SIM_PORT_BASE, check_instance
from ftsitl.mavlink.text import c_string, statustexts

from .disturbances import disturbance_torque, wind_force  # noqa: E402
from .events import apply_event, event_tick  # noqa: E402
from .sim_params import SimParams  # noqa: E402
from .wire import (N_WIRE_SENSORS, SENSOR_DATAGRAM_MAX, decode_actuators_into, encode_sensors_into,  # noqa: E402
                   hil_state_quaternion_fields, pack_sensor_datagram)

CONTROL_RATE_HZ = 500.0
TICK_US = 2000
STATE_LOG_COLUMNS = ("t", "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
                     "w1", "w2", "w3", "w4", "wind_x", "wind_y", "wind_z", "dist_p", "dist_q", "dist_r",
                     "crashed")
RESEND_S = 0.1
HOLD_NOTICE_S = 0.5
PEER_TTL_S = 10.0
MAX_PEERS = 8
MAX_WAIT_S = 0.05          # longest blocking wait, so signals and timers are seen promptly
FAILURE_TYPE_WRONG = 4


class PlantNode:
    """One plant process: a :class:`sitl_plant.world.World` behind a MAVLink UDP socket."""

    def __init__(self, world, *, instance: int = 0, port: int | None = None,
                 autopilot_port: int | None = None, host: str = "127.0.0.1", lockstep: bool = True,
                 speed: float | None = None, events=(), hold_tick: int = -1, state_log=None,
                 state_log_every: int = 1, state_rate: float = 0.0, ap_timeout: float = 0.5,
                 duration: float | None = None, spin_us: float = 300.0, log=None):
        ratio = world.physics_rate_hz / CONTROL_RATE_HZ
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError("the physics rate must be a whole multiple of the 500 Hz control rate")
        check_instance(instance)
        self.world = world
        self.steps_per_tick = int(round(ratio))
        self.instance = int(instance)
        self.sysid = self.instance + 1
        self.compid = PLANT_COMPID
        self.host = host
        self.port = PLANT_PORT_BASE + self.instance if port is None else int(port)
        ap_port = SIM_PORT_BASE + self.instance if autopilot_port is None else int(autopilot_port)
        self.ap_addr = (host, ap_port)
        self.lockstep = bool(lockstep)
        self.speed = float((0.0 if lockstep else 1.0) if speed is None else speed)
        if not self.lockstep and not self.speed > 0:
            raise ValueError("real time needs --speed > 0")
        self.events = sorted(events, key=lambda e: e.t)
        self._event_ticks = [event_tick(e.t) for e in self.events]
        self._next_event = 0
        self.hold_tick = int(hold_tick)
        self.state_rate = float(state_rate)
        self.ap_timeout = float(ap_timeout)
        self.max_tick = None if duration is None else int(round(duration * CONTROL_RATE_HZ))
        self.spin_s = max(0.0, float(spin_us)) * 1e-6
        self.log = log or sys.stderr
        self.tick = 0
        self.params = SimParams(world, self)
        self.stats = dict(datagrams=0, bad_datagrams=0, truncated=0, bad_frames=0, foreign_actuators=0,
                          stale_actuators=0, not_for_us=0, unhandled=0, commands=0, param_sets=0,
                          sensor_sends=0, resends=0, ticks=0, handler_errors=0)
        self._state_log_path = state_log
        self._state_log_every = max(1, int(state_log_every))
        self._stop = False
        # buffers of the hot path
        self._meas_wire = np.empty(N_WIRE_SENSORS, dtype=np.float32)
        self._dgram = np.zeros(SENSOR_DATAGRAM_MAX, dtype=np.uint8)
        self._dgram_view = memoryview(self._dgram)
        self._dgram_len = 0
        self._controls = np.zeros(4, dtype=np.float32)
        self._cmd = np.zeros(4)
        self._zero = np.zeros(4)
        self._armed = False
        self._w_max = float(world.nominal_airframe.w_max)
        self._row = np.empty(len(STATE_LOG_COLUMNS))
        self._wind_buf = np.zeros(3)
        self._dist_buf = np.zeros(3)
        self._crash_logged = False
        self._link_mavs: dict = {}   # destination address -> MAVLink (that link's sequence)
        self._sensor_seq = 0
        self._peers: dict = {}
        self._want_usec = -1
        self._got = True          # nothing is awaited outside _await_actuator

    # ------------------------------------------------------------------ running
    def stop(self, *_):
        self._stop = True

    def warm_up(self) -> None:
        """Compile the numba kernels on a throwaway world before the socket opens."""
        from .world import World

        w = World(self.world.nominal_airframe, seed=0)
        w.advance(self._zero, self.steps_per_tick)
        encode_sensors_into(w.measure(), self._meas_wire)
        pack_sensor_datagram(self._meas_wire, 0, 0, self.sysid, self.compid, self._dgram)
        decode_actuators_into(self._controls, self._w_max, self._cmd)

    def run(self) -> dict:
        """Serve until stopped (SIGINT/SIGTERM via :meth:`stop`) or ``duration`` is reached."""
        self.warm_up()
        self.mav = mavlink2.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)
        self.parser = new_parser()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind((self.host, self.port))
        self.port = self.sock.getsockname()[1]
        self.sock.setblocking(False)
        self._log_file = (open_log(self._state_log_path, "state", STATE_LOG_COLUMNS)
                          if self._state_log_path else None)
        mode = "lockstep" if self.lockstep else "real time"
        self._say(f"sysid {self.sysid} compid {self.compid} on udp {self.host}:{self.port}, "
                  f"autopilot at {self.ap_addr[0]}:{self.ap_addr[1]}, {mode}, speed {self.speed:g}")
        t_start = time.monotonic()
        try:
            self._loop()
        finally:
            if self._log_file:
                self._log_file.close()
            self.sock.close()
            self.stats["ticks"] = self.tick
            self.stats["crashed"] = self.world.crashed
            self.stats["crash_reason"] = self.world.crash_reason or None
            self.stats["wall_s"] = round(time.monotonic() - t_start, 3)
            print(json.dumps({"plant_stats": self.stats}), file=self.log, flush=True)
        return self.stats

    def _loop(self):
        now = time.monotonic()
        self._next_hb = now
        self._ap_last = None          # wall time of the last actuator message from the autopilot
        self._ap_silent = False
        self._anchor = (now, 0)       # (wall, tick) of the pacing reference
        self._held_notice = None      # wall time of the last SIM_HELD notice of this hold
        self._notice_due = 0.0
        tick_dt = 1.0 / CONTROL_RATE_HZ
        while not self._stop:
            if self.max_tick is not None and self.tick >= self.max_tick:
                self._say(f"duration reached at t = {self.tick * tick_dt:.3f} s")
                return
            self._apply_due_events()
            if 0 <= self.hold_tick <= self.tick:
                self._hold()
                continue
            self._held_notice = None
            if self._log_file and self.tick % self._state_log_every == 0:
                self._write_state()
            self._sample_and_send()
            if (self.lockstep or self._ap_last is None) and not self._await_actuator():
                return   # stopped
            cmd = self._cmd if self._armed else self._zero
            self.world.advance(cmd, self.steps_per_tick)
            self.tick += 1
            if self.world.crashed and not self._crash_logged:
                self._crash_logged = True
                self._say(f"crashed: {self.world.crash_reason}")
                self._announce_crash()
            if self.state_rate > 0 and self._peers:
                self._maybe_send_state()
            if self.speed > 0:
                self._pace()
            else:
                self._periodic(time.monotonic())

    # ------------------------------------------------------------------ steps
    def _apply_due_events(self):
        while self._next_event < len(self.events) and self._event_ticks[self._next_event] <= self.tick:
            ev = self.events[self._next_event]
            self._next_event += 1
            try:
                what = apply_event(self.world, ev)
            except ValueError as e:
                what = f"refused: {e}"
            self._say(f"event at t = {self.tick / CONTROL_RATE_HZ:.3f} s: {ev.kind}: {what}")

    def _sample_and_send(self):
        meas = self.world.measure()
        encode_sensors_into(meas, self._meas_wire)
        self._dgram_len = pack_sensor_datagram(self._meas_wire, self.tick * TICK_US, self._sensor_seq,
                                               self.sysid, self.compid, self._dgram)
        self._sensor_seq = (self._sensor_seq + 5) & 0xFF
        self._send_sensors()

    def _send_sensors(self):
        try:
            self.sock.sendto(self._dgram_view[: self._dgram_len], self.ap_addr)
        except OSError:
            pass
        self.stats["sensor_sends"] += 1
        self._sent_at = time.monotonic()

    def _await_actuator(self) -> bool:
        """Lockstep: serve the socket until the answer to the current tick arrives."""
        want = self.tick * TICK_US
        self._want_usec = want
        self._got = False
        try:
            return self._wait_answer()
        finally:
            self._got = True

    def _wait_answer(self) -> bool:
        sent = self._sent_at
        next_resend = sent + RESEND_S
        spin_end = sent + self.spin_s
        sock = self.sock
        while not self._stop:
            try:
                data, addr = sock.recvfrom(4096)
            except BlockingIOError:
                now = time.monotonic()
                if now < spin_end:
                    os.sched_yield()   # let the other side run if it shares this core
                    continue
                self._periodic(now)   # a hold set now applies from the next tick on
                if not self._ap_silent and now - sent > self.ap_timeout:
                    self._ap_silent = True
                    if self._ap_last is None:
                        self._say("waiting for the autopilot (no answer yet); re-sending every "
                                  f"{RESEND_S:g} s")
                    else:
                        self._say(f"autopilot silent: no answer for {now - max(sent, self._ap_last):.2f} s "
                                  f"wall at t = {self.tick / CONTROL_RATE_HZ:.3f} s; holding, re-sending")
                if now >= next_resend:
                    self._send_sensors()
                    self.stats["resends"] += 1
                    self._sent_at = sent   # keep measuring silence from the first send
                    next_resend = now + RESEND_S
                timeout = min(next_resend, self._next_hb) - now
                select.select([sock], [], [], max(0.0, min(timeout, MAX_WAIT_S)))
                continue
            except OSError:
                continue   # ICMP port unreachable from an earlier send: the peer is gone
            self._on_datagram(data, addr)
            if self._got:
                return True
        return False

    def _pace(self):
        """Wait (serving the socket) until the wall time of the next tick."""
        speed = self.speed
        w0, k0 = self._anchor
        if getattr(self, "_anchor_speed", None) != speed:
            self._anchor_speed = speed
            self._anchor = (time.monotonic(), self.tick)
            return
        due = w0 + (self.tick - k0) / (CONTROL_RATE_HZ * speed)
        now = time.monotonic()
        if now - due > 0.2:   # far behind (stalled or too slow): re-anchor instead of racing
            self._anchor = (now, self.tick)
            due = now
        while not self._stop:
            self._periodic(now)
            if not self.lockstep:
                self._check_realtime_silence(now)
            if now >= due:
                return
            self._serve(min(due - now, MAX_WAIT_S))
            now = time.monotonic()

    def _check_realtime_silence(self, now):
        last = self._ap_last if self._ap_last is not None else self._anchor[0]
        if not self._ap_silent and now - last > self.ap_timeout:
            self._ap_silent = True
            self._say(f"autopilot silent for {now - last:.2f} s wall at t = "
                      f"{self.tick / CONTROL_RATE_HZ:.3f} s; keeping the last command")

    def set_hold_tick(self, tick: int) -> None:
        """SIM_HOLD_TICK: hold before the sample of this tick (-1: never). If that holds the
        plant now, the SIM_HELD notice goes out at once."""
        self.hold_tick = int(tick)
        self._notice_due = 0.0

    def _hold(self):
        now = time.monotonic()
        if self._held_notice is None:
            self._say(f"holding at tick {self.tick} (t = {self.tick / CONTROL_RATE_HZ:.3f} s)")
            self._notice_due = 0.0
        if now >= self._notice_due:
            self._held_notice = now
            self._notice_due = now + HOLD_NOTICE_S
            msg = self.mav.named_value_int_encode(self._time_boot_ms(), b"SIM_HELD", self.tick)
            for addr in list(self._peers):
                self._send(msg, addr)
        self._periodic(now)
        self._serve(MAX_WAIT_S)
        self._anchor = (time.monotonic(), self.tick)

    def _serve(self, timeout: float):
        """Handle whatever arrives within timeout (s), then everything already queued."""
        sock = self.sock
        try:
            ready, _, _ = select.select([sock], [], [], max(0.0, timeout))
        except InterruptedError:
            return
        if not ready:
            return
        for _ in range(256):
            try:
                data, addr = sock.recvfrom(4096)
            except BlockingIOError:
                return
            except OSError:
                continue
            self._on_datagram(data, addr)

    def set_speed(self, speed: float) -> None:
        """Change the pacing factor (SIM_SPEEDUP); 0 = unpaced, allowed in lockstep only."""
        if not self.lockstep and not speed > 0:
            raise ValueError("real time needs SIM_SPEEDUP > 0")
        self.speed = float(speed)

    def _periodic(self, now) -> None:
        """Heartbeats to the autopilot and the peers, 1 Hz wall clock."""
        if now >= self._next_hb:
            self._next_hb = now + 1.0
            self._expire_peers(now)
            crashed = self.world.crashed
            hb = self.mav.heartbeat_encode(mavlink2.MAV_TYPE_GENERIC, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                                           mavlink2.MAV_STATE_EMERGENCY if crashed else mavlink2.MAV_STATE_ACTIVE)
            msgs = [hb]
            if crashed:
                msgs.append(self.mav.named_value_int_encode(self._time_boot_ms(), b"SIM_CRASH", 1))
            for addr in [self.ap_addr] + list(self._peers):
                for msg in msgs:
                    self._send(msg, addr)

    # ------------------------------------------------------------------ input
    def _on_datagram(self, data, addr):
        stats = self.stats
        stats["datagrams"] += 1
        msgs = parse_datagram(self.parser, data, stats)
        if not msgs:
            return
        from_ap = addr == self.ap_addr
        for m in msgs:
            mid = m.id
            if mid == mavlink2.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS:
                if not from_ap or m.get_srcSystem() != self.sysid:
                    stats["foreign_actuators"] += 1
                    continue
                if self.lockstep and (self._got or m.time_usec != self._want_usec):
                    stats["stale_actuators"] += 1
                    continue
                self._got = True
                c = m.controls
                self._controls[0] = c[0]; self._controls[1] = c[1]
                self._controls[2] = c[2]; self._controls[3] = c[3]
                decode_actuators_into(self._controls, self._w_max, self._cmd)
                self._armed = bool(m.mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
                self._ap_last = time.monotonic()
                if self._ap_silent:
                    self._ap_silent = False
                    self._say(f"autopilot is back at t = {self.tick / CONTROL_RATE_HZ:.3f} s")
            else:
                try:
                    self._on_message(m, addr, from_ap)
                except Exception as e:   # no datagram may stop the simulator
                    stats["handler_errors"] += 1
                    self._say(f"{m.get_type()} from {addr[0]}:{addr[1]} dropped: {type(e).__name__}: {e}")

    def _on_message(self, m, addr, from_ap):
        if not from_ap:
            self._peers[addr] = time.monotonic()
            if len(self._peers) > MAX_PEERS:
                del self._peers[min(self._peers, key=self._peers.get)]
        mtype = m.get_type()
        if mtype == "HEARTBEAT":
            return
        ts = getattr(m, "target_system", None)
        tc = getattr(m, "target_component", None)
        if ts is not None and ts not in (0, self.sysid) or tc is not None and tc not in (0, self.compid):
            self.stats["not_for_us"] += 1
            return
        if mtype in ("COMMAND_LONG", "COMMAND_INT"):
            self.stats["commands"] += 1
            self._on_command(m, addr, tc == 0)
        elif mtype == "PARAM_REQUEST_LIST":
            for i in range(len(self.params)):
                self._send_param(i, addr)
        elif mtype == "PARAM_REQUEST_READ":
            name = c_string(m.param_id)
            i = m.param_index if m.param_index >= 0 else self.params.index.get(name)
            if i is not None and 0 <= i < len(self.params):
                self._send_param(i, addr)
        elif mtype == "PARAM_SET":
            name = c_string(m.param_id)
            if name not in self.params.index:
                self.stats["unhandled"] += 1
                return
            self.stats["param_sets"] += 1
            try:
                v = self.params.set(name, m.param_value)
                self._say(f"{name} = {v:g} (from {addr[0]}:{addr[1]})")
            except ValueError as e:
                for msg in self._statustexts(mavlink2.MAV_SEVERITY_WARNING, f"plant: {e}"):
                    self._send(msg, addr)
            self._send_param(self.params.index[name], addr)
        else:
            self.stats["unhandled"] += 1

    def _on_command(self, m, addr, broadcast):
        cmd = m.command
        if cmd != mavlink2.MAV_CMD_INJECT_FAILURE:
            if not broadcast:
                self._ack(m, addr, mavlink2.MAV_RESULT_UNSUPPORTED)
            return
        unit, ftype, inst, p4 = m.param1, m.param2, m.param3, m.param4
        if unit != mavlink2.FAILURE_UNIT_SYSTEM_MOTOR or ftype not in (
                mavlink2.FAILURE_TYPE_OK, mavlink2.FAILURE_TYPE_OFF, FAILURE_TYPE_WRONG):
            self._ack(m, addr, mavlink2.MAV_RESULT_UNSUPPORTED)
            return
        if inst not in (0, 1, 2, 3, 4):
            self._ack(m, addr, mavlink2.MAV_RESULT_DENIED)
            return
        if ftype == mavlink2.FAILURE_TYPE_OK:
            eff = 1.0
        elif ftype == mavlink2.FAILURE_TYPE_OFF:
            eff = 0.0
        else:
            eff = p4
            if not (0.0 <= eff <= 1.0):
                self._ack(m, addr, mavlink2.MAV_RESULT_DENIED)
                return
        rotors = (1, 2, 3, 4) if inst == 0 else (int(inst),)
        for r in rotors:
            self.world.set_rotor_effectiveness(r, eff)
        self._say(f"injected: rotor(s) {','.join(map(str, rotors))} effectiveness {eff:g} at "
                  f"t = {self.tick / CONTROL_RATE_HZ:.3f} s (from {addr[0]}:{addr[1]})")
        self._ack(m, addr, mavlink2.MAV_RESULT_ACCEPTED)

    # ------------------------------------------------------------------ output
    def _send(self, msg, addr):
        mav = self._link_mavs.get(addr)
        if mav is None:
            if len(self._link_mavs) > 64:
                self._link_mavs.pop(next(iter(self._link_mavs)))
            mav = self._link_mavs[addr] = mavlink2.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)
        try:
            self.sock.sendto(pack_next(msg, mav), addr)
        except OSError:
            pass

    def _statustexts(self, severity, text):
        return statustexts(self.mav, severity, text)

    def _announce_crash(self):
        msgs = self._statustexts(mavlink2.MAV_SEVERITY_CRITICAL, f"Plant: crashed: {self.world.crash_reason}")
        msgs.append(self.mav.named_value_int_encode(self._time_boot_ms(), b"SIM_CRASH", 1))
        for addr in [self.ap_addr] + list(self._peers):
            for msg in msgs:
                self._send(msg, addr)

    def _ack(self, m, addr, result):
        self._send(self.mav.command_ack_encode(m.command, result, 0, 0, m.get_srcSystem(),
                                               m.get_srcComponent()), addr)

    def _send_param(self, i, addr):
        s = self.params.specs[i]
        self._send(self.mav.param_value_encode(s.name.encode(), self.params.get(s.name),
                                               mavlink2.MAV_PARAM_TYPE_REAL32, len(self.params), i), addr)

    def _time_boot_ms(self) -> int:
        return (self.tick * TICK_US // 1000) & 0xFFFFFFFF

    def _write_state(self):
        r = self._row
        w = self.world
        arr = w.kernel_arrays()
        r[0] = self.tick * (1.0 / CONTROL_RATE_HZ)   # the tick's nominal time (w.t up to rounding)
        r[1:13] = arr["state"]
        r[13:17] = arr["rotor_w"]
        wind_force(arr["wind"], r[0], self._wind_buf)
        disturbance_torque(arr["torque"], r[0], self._dist_buf)
        r[17:20] = self._wind_buf
        r[20:23] = self._dist_buf
        r[23] = 1.0 if w.crashed else 0.0
        self._log_file.write(r.tobytes())

    def _maybe_send_state(self):
        every = max(1, int(round(CONTROL_RATE_HZ / self.state_rate)))
        if self.tick % every:
            return
        msg = self.mav.hil_state_quaternion_encode(self.tick * TICK_US,
                                                   *hil_state_quaternion_fields(self.world.truth()))
        for addr in list(self._peers):
            self._send(msg, addr)

    def _expire_peers(self, now):
        for addr, seen in list(self._peers.items()):
            if now - seen > PEER_TTL_S:
                del self._peers[addr]

    def _say(self, text: str):
        print(f"sitl-plant[{self.instance}]: {text}", file=self.log, flush=True)


__all__ = ["PlantNode", "STATE_LOG_COLUMNS"]
