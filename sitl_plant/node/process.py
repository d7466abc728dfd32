"""The plant process: :class:`PlantNode` steps a :class:`sitl_plant.world.World` behind one
MAVLink UDP socket (the rules are in the package docstring, :mod:`sitl_plant.node`).

Loop, per control tick: apply the timed events due; hold while SIM_HOLD_TICK says so; log the
state; send the sensor sample; in lockstep (and before the first answer in real time) serve
the socket until the answer to this tick comes (poll ``spin_us``, then ``select``; re-send
every 0.1 s while the autopilot is silent); step the world two physics steps; then pace to
the wall clock when ``speed`` > 0. The poll saves the wake-up latency only when there is no
time to spare: it is done unpaced, and paced when the last tick found the wall clock ahead of
it (no pacing wait) and a tick's wall time is under :data:`POLL_PACED_TICKS` poll windows
(above 1.7x at the defaults). Not while the pacing sleeps anyway, nor at 1x when behind: there
a tick has 2 ms and the answer comes in 0.1-0.3 ms, so being behind means the cores are
contended (a fleet), and polling would take the CPU from the processes it waits for.
"""

from __future__ import annotations

import os
import select
import sys
import time

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.datagram import new_parser, pack_next, parse_datagram
from ftsitl.mavlink.ports import PLANT_COMPID, PLANT_PORT_BASE, SIM_PORT_BASE, check_instance
from ftsitl.mavlink.signing import SIGNED, advance_timestamp, sign_outgoing, stop_signing
from ftsitl.mavlink.text import statustexts
from ftsitl.node import Budget, Peers, poller, run_report, send_to, udp_socket, wait_ms

from ..sim_params import SimParams
from ..wire import hil_state_quaternion_fields
from . import checkpoint as ckpt
from .events import EventSchedule, injection
from .params_protocol import PARAM_MESSAGES, ParamProtocol
from .sim_link import TICK_US, SensorLink
from .state_log import StateLog
from .topics import PlantTopics
from .trust import PlantTrust

CONTROL_RATE_HZ = 500.0
RESEND_S = 0.1
HOLD_NOTICE_S = 0.5
MAX_WAIT_S = 0.05          # longest blocking wait, so signals and timers are seen promptly
RCVBUF_BYTES = 1 << 20
MAX_LINK_SEQUENCES = 64    # destinations with their own MAVLink sequence
BUDGET_RATE = 400.0        # units per second per sender other than the autopilot (ftsitl.node.Budget)
BUDGET_BURST = 800.0
POLL_PACED_TICKS = 4.0     # paced and behind: poll only if a tick's wall time is under this many poll windows
STALL_S = (0.1, 0.5)       # answer waits longer than these are counted (stalls_0_1s, stalls_0_5s)


class PlantNode:
    """One plant process: a :class:`sitl_plant.world.World` behind a MAVLink UDP socket."""

    def __init__(self, world, *, instance: int = 0, port: int | None = None,
                 autopilot_port: int | None = None, host: str = "127.0.0.1", lockstep: bool = True,
                 speed: float | None = None, events=(), hold_tick: int = -1, state_log=None,
                 state_log_every: int = 1, state_rate: float = 0.0, ap_timeout: float = 0.25,
                 duration: float | None = None, spin_us: float = 300.0, log=None, checkpoint=None,
                 zenoh=None):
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
        self.events = EventSchedule(events)
        self.hold_tick = int(hold_tick)
        self.state_rate = float(state_rate)
        self.ap_timeout = float(ap_timeout)
        self.max_tick = None if duration is None else int(round(duration * CONTROL_RATE_HZ))
        self.spin_s = max(0.0, float(spin_us)) * 1e-6
        self._behind = True           # the last tick had no pacing wait to spare (see _pace)
        self.log = log or sys.stderr
        self.tick = 0
        self.params = SimParams(world, self)
        self.stats = dict(datagrams=0, bad_datagrams=0, truncated=0, bad_frames=0, foreign_actuators=0,
                          stale_actuators=0, not_for_us=0, unhandled=0, commands=0, param_sets=0,
                          sensor_sends=0, resends=0, ticks=0, handler_errors=0, rate_limited=0, refused=0,
                          answer_wait_max_s=0.0, stalls_0_1s=0, stalls_0_5s=0, resumed_at_tick=None)
        self.topics = PlantTopics.open(zenoh, self.sysid, world, self.params, self.stats) if zenoh else None
        self.link = SensorLink(self.ap_addr, self.sysid, self.compid, self.lockstep,
                               world.nominal_airframe.w_max, self.stats)
        self._state_log_path = state_log
        self._state_log_every = state_log_every
        self._state_log = None
        self._stop = False
        self._crash_logged = False
        self._link_mavs: dict = {}   # destination address -> MAVLink (that link's sequence)
        self._signer = mavlink2.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)
        self._peers = Peers()
        self.trust = PlantTrust(self.ap_addr)
        self.budget = Budget(BUDGET_RATE, BUDGET_BURST)
        self._checkpoint = ckpt.Checkpoint(checkpoint) if checkpoint else None
        self._checkpoint_failed = False
        self._reboot_pending = False

    # ------------------------------------------------------------------ running
    def stop(self, *_):
        self._stop = True

    def warm_up(self) -> None:
        """Compile the numba kernels on a throwaway world before the socket opens."""
        from ..world import World

        w = World(self.world.nominal_airframe, seed=0)
        w.advance(self.link.command, self.steps_per_tick)
        self.link.warm_up(w.measure())

    def run(self) -> dict:
        """Serve until stopped (SIGINT/SIGTERM via :meth:`stop`) or ``duration`` is reached."""
        self.warm_up()
        self.mav = mavlink2.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)
        self.parser = new_parser()
        self.sock = self.link.sock = udp_socket(self.host, self.port, RCVBUF_BYTES)
        self._look = poller(self.sock)   # (fd, events) if a datagram is queued (ftsitl.node.poller)
        self.port = self.sock.getsockname()[1]
        self.param_protocol = ParamProtocol(self.params, self.mav, self.stats)
        self._boot_snapshot = self.world.snapshot()     # what a reboot goes back to
        if self._checkpoint is not None:
            self._resume()
        mode = "lockstep" if self.lockstep else "real time"
        self._say(f"sysid {self.sysid} compid {self.compid} on udp {self.host}:{self.port}, "
                  f"autopilot at {self.ap_addr[0]}:{self.ap_addr[1]}, {mode}, speed {self.speed:g}")
        with run_report("plant_stats", self.stats, self.log):
            try:
                if self._state_log_path:
                    self._state_log = StateLog(self._state_log_path, self._state_log_every)
                self._loop()
            finally:
                if self._state_log:
                    self._state_log.close()
                if self.topics is not None:
                    self.topics.close()
                if self._checkpoint is not None:
                    self._checkpoint.close()
                self.sock.close()
                self.stats["ticks"] = self.tick
                self.stats["crashed"] = self.world.crashed
                self.stats["crash_reason"] = self.world.crash_reason or None
        return self.stats

    def _resume(self):
        """``--checkpoint``: go on from the saved world, if there is one."""
        tick, why = ckpt.load(self._checkpoint.path, self.world)
        if why:
            self._say(why)
        if tick is not None:
            self.tick = tick
            self.events.skip_to(tick)
            self.stats["resumed_at_tick"] = tick
            self._say(f"resumed from {self._checkpoint.path} at tick {tick} "
                      f"(t = {tick / CONTROL_RATE_HZ:.3f} s)")

    def _save_checkpoint(self):
        try:
            self._checkpoint.save(self.world, self.tick)
        except OSError as e:
            if not self._checkpoint_failed:
                self._checkpoint_failed = True
                self._say(f"cannot write the checkpoint {self._checkpoint.path}: {e}")

    def _loop(self):
        now = time.monotonic()
        self._next_hb = now
        self._ap_silent = False
        self._anchor = (now, 0)       # (wall, tick) of the pacing reference
        self._held_notice = None      # wall time of the last SIM_HELD notice of this hold
        self._notice_due = 0.0
        tick_dt = 1.0 / CONTROL_RATE_HZ
        link = self.link
        while not self._stop:
            if self._reboot_pending:
                self._reboot()
            if self.max_tick is not None and self.tick >= self.max_tick:
                self._say(f"duration reached at t = {self.tick * tick_dt:.3f} s")
                return
            if self.tick >= self.events.next_tick:
                for line in self.events.apply_due(self.world, self.tick):
                    self._say(line)
            if 0 <= self.hold_tick <= self.tick:
                self._hold()
                continue
            self._held_notice = None
            if self._state_log:
                self._state_log.at_tick(self.world, self.tick)
            link.send_sample(self.world.measure(), self.tick)
            if self.topics is not None:   # while the autopilot steps; never waits (DROP)
                self.topics.publish(self.tick)
            if (self.lockstep or link.last_answer is None) and not self._await_actuator():
                return   # stopped
            self.world.advance(link.command, self.steps_per_tick)
            self.tick += 1
            if self._checkpoint is not None and self.tick % ckpt.EVERY_TICKS == 0:
                self._save_checkpoint()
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

    # ------------------------------------------------------------------ waiting
    def _await_actuator(self) -> bool:
        """Lockstep: serve the socket until the answer to the current tick arrives."""
        self.link.expect(self.tick)
        try:
            return self._wait_answer()
        finally:
            self.link.got = True

    def _wait_answer(self) -> bool:
        link = self.link
        sent = link.sent_at
        next_resend = sent + RESEND_S
        spin = self._poll_paced()
        spin_end = sent + self.spin_s if spin else sent
        sock = self.sock
        look = self._look
        queued = spin and bool(look(0))   # paced, the answer is never back yet: wait at once
        while not self._stop:
            if not queued:   # look, do not read: an empty read raises (ftsitl.node.poller)
                now = time.monotonic()
                if now < spin_end:
                    os.sched_yield()   # let the other side run if it shares this core
                    queued = bool(look(0))
                    continue
                self._periodic(now)   # a hold set now applies from the next tick on
                if not self._ap_silent and now - sent > self.ap_timeout:
                    self._ap_silent = True
                    if link.last_answer is None:
                        self._say("waiting for the autopilot (no answer yet); re-sending every "
                                  f"{RESEND_S:g} s")
                    else:
                        silent = now - max(sent, link.last_answer)
                        self._say(f"autopilot silent: no answer for {silent:.2f} s "
                                  f"wall at t = {self.tick / CONTROL_RATE_HZ:.3f} s; holding, re-sending")
                if now >= next_resend:
                    link.resend()
                    self.stats["resends"] += 1
                    link.sent_at = sent   # keep measuring silence from the first send
                    next_resend = now + RESEND_S
                timeout = min(next_resend, self._next_hb) - now
                try:
                    queued = bool(look(wait_ms(min(timeout, MAX_WAIT_S))))
                except InterruptedError:
                    pass
                continue
            try:
                data, addr = sock.recvfrom(4096)
            except BlockingIOError:
                queued = False
                continue
            except OSError:
                continue   # ICMP port unreachable from an earlier send: the peer is gone
            self._on_datagram(data, addr)
            if link.got:
                if link.last_answer is not None and self.tick > 0:
                    self._count_wait(time.monotonic() - sent)
                return True
            queued = bool(look(0))
        return False

    def _count_wait(self, wait: float) -> None:
        """Lockstep: how long the answer to a sample took (wall s), for the stall counters."""
        stats = self.stats
        if wait > stats["answer_wait_max_s"]:
            stats["answer_wait_max_s"] = round(wait, 4)
        if wait > STALL_S[0]:
            stats["stalls_0_1s"] += 1
            if wait > STALL_S[1]:
                stats["stalls_0_5s"] += 1

    def _poll_paced(self) -> bool:
        """Whether to poll for the answer (see the module docstring)."""
        if not self.speed > 0:
            return True
        return self._behind and 1.0 / (CONTROL_RATE_HZ * self.speed) < POLL_PACED_TICKS * self.spin_s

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
        self._behind = now >= due
        while not self._stop:
            self._periodic(now)
            if not self.lockstep:
                self._check_realtime_silence(now)
            if now >= due:
                return
            self._serve(min(due - now, MAX_WAIT_S))
            now = time.monotonic()

    def _check_realtime_silence(self, now):
        last = self.link.last_answer if self.link.last_answer is not None else self._anchor[0]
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
            for addr in [self.ap_addr] + list(self._peers):   # the autopilot forwards it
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
        look = self._look
        for _ in range(256):
            try:
                data, addr = sock.recvfrom(4096)
            except BlockingIOError:
                return
            except OSError:
                continue
            self._on_datagram(data, addr)
            if not look(0):   # nothing more queued: no read that raises
                return

    def set_speed(self, speed: float) -> None:
        """Change the pacing factor (SIM_SPEEDUP); 0 = unpaced, allowed in lockstep only."""
        if not self.lockstep and not speed > 0:
            raise ValueError("real time needs SIM_SPEEDUP > 0")
        self.speed = float(speed)

    def _periodic(self, now) -> None:
        """Heartbeats to the autopilot and the peers, 1 Hz wall clock."""
        if now >= self._next_hb:
            self._next_hb = now + 1.0
            self._peers.expire(now)
            if self.trust.key is not None:
                advance_timestamp(self._signer, self.trust.signature.now())
            crashed = self.world.crashed
            state = mavlink2.MAV_STATE_EMERGENCY if crashed else mavlink2.MAV_STATE_ACTIVE
            msgs = [self.mav.heartbeat_encode(mavlink2.MAV_TYPE_GENERIC, mavlink2.MAV_AUTOPILOT_INVALID,
                                              0, 0, state)]
            if crashed:
                msgs.append(self.mav.named_value_int_encode(self._time_boot_ms(), b"SIM_CRASH", 1))
            self._send_all(msgs)

    # ------------------------------------------------------------------ input
    def _on_datagram(self, data, addr):
        stats = self.stats
        stats["datagrams"] += 1
        from_ap = addr == self.ap_addr
        if from_ap:   # the usual answer, without pymavlink (70 us of the paced loop)
            taken = self.link.on_actuator_datagram(data, time.monotonic())
            if taken is not None:
                if taken and self._ap_silent:
                    self._autopilot_back()
                return
        msgs = parse_datagram(self.parser, data, stats)
        if not msgs:
            return
        for m in msgs:
            if m.id == mavlink2.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS:
                if self.link.on_actuators(m, from_ap, time.monotonic()) and self._ap_silent:
                    self._autopilot_back()
            else:
                try:
                    self._on_message(m, addr, from_ap)
                except Exception as e:   # no datagram may stop the simulator
                    stats["handler_errors"] += 1
                    self._say(f"{m.get_type()} from {addr[0]}:{addr[1]} dropped: {type(e).__name__}: {e}")

    def _autopilot_back(self):
        self._ap_silent = False
        self._say(f"autopilot is back at t = {self.tick / CONTROL_RATE_HZ:.3f} s")

    def _on_message(self, m, addr, from_ap):
        if not from_ap:
            now = time.monotonic()
            n = len(self.params) if m.get_type() == "PARAM_REQUEST_LIST" else 1
            if not self.budget.spend(addr, n, now):
                self.stats["rate_limited"] += 1
                return
        ok, reason = self.trust.judge(m, addr)
        if not ok:
            self.stats["refused"] += 1
            key = f"refused_{reason}"
            self.stats[key] = self.stats.get(key, 0) + 1
            return
        if not from_ap:
            self._peers.heard(addr, now, trusted=reason == SIGNED)
        mtype = m.get_type()
        if mtype == "HEARTBEAT":
            return
        if mtype == "SETUP_SIGNING":
            self._setup_signing(m)
            return
        ts = getattr(m, "target_system", None)
        tc = getattr(m, "target_component", None)
        if ts is not None and ts not in (0, self.sysid) or tc is not None and tc not in (0, self.compid):
            self.stats["not_for_us"] += 1
            return
        if mtype in ("COMMAND_LONG", "COMMAND_INT"):
            self.stats["commands"] += 1
            self._on_command(m, addr, tc == 0)
        elif mtype in PARAM_MESSAGES:
            replies, note = self.param_protocol.handle(m)
            if note is not None:
                self._say(f"{note} (from {addr[0]}:{addr[1]})")
            for msg in replies:
                self._send(msg, addr)
        else:
            self.stats["unhandled"] += 1

    def _setup_signing(self, m):
        """The key from the autopilot: sign what the plant sends, accept signed senders."""
        try:
            key = self.trust.setup_signing(m)
        except ValueError as e:
            self._say(f"SETUP_SIGNING from the autopilot refused: {e}")
            return
        if key is None:
            stop_signing(self._signer)
        else:
            sign_outgoing(self._signer, key, timestamp=self.trust.signature.now())
        self._say("signing " + ("on: the autopilot's key" if key is not None else "off"))

    def _on_command(self, m, addr, broadcast):
        if m.command == mavlink2.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN and not broadcast:
            # p1 1 reboot (at the next tick: the world as at start, time 0), 0 nothing
            result = mavlink2.MAV_RESULT_ACCEPTED if m.param1 in (0, 1) else mavlink2.MAV_RESULT_UNSUPPORTED
            self._reboot_pending = self._reboot_pending or (m.param1 == 1)
            self._send(self.mav.command_ack_encode(m.command, result, 0, 0, m.get_srcSystem(),
                                                   m.get_srcComponent()), addr)
            return
        inj = injection(m.command, m.param1, m.param2, m.param3, m.param4, broadcast)
        if inj.result is None:
            return
        if inj.result == mavlink2.MAV_RESULT_ACCEPTED:
            for r in inj.rotors:
                self.world.set_rotor_effectiveness(r, inj.effectiveness)
            self._say(f"injected: rotor(s) {','.join(map(str, inj.rotors))} effectiveness "
                      f"{inj.effectiveness:g} at t = {self.tick / CONTROL_RATE_HZ:.3f} s "
                      f"(from {addr[0]}:{addr[1]})")
        self._send(self.mav.command_ack_encode(m.command, inj.result, 0, 0, m.get_srcSystem(),
                                               m.get_srcComponent()), addr)

    def _reboot(self):
        """The simulator starts again: the vehicle on the ground at home, whole, t = 0 (the
        autopilot sees its time go back: "simulator restarted"); SIM_* settings stay, the
        scheduled events of the command line do not run again."""
        self._reboot_pending = False
        self.world.reboot(self._boot_snapshot)
        self.tick = 0
        self.events = EventSchedule(())
        self._crash_logged = False
        self._anchor = (time.monotonic(), 0)
        self._say("rebooted: the world as at start, t = 0")
        self._send_all(statustexts(self.mav, mavlink2.MAV_SEVERITY_NOTICE, "Plant: rebooted (t = 0)"))

    # ------------------------------------------------------------------ output
    def _send(self, msg, addr):
        """``msg`` to ``addr``, packed on that destination's own sequence."""
        mav = self._link_mavs.get(addr)
        if mav is None:
            if len(self._link_mavs) > MAX_LINK_SEQUENCES:
                self._link_mavs.pop(next(iter(self._link_mavs)))
            mav = mavlink2.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)
            mav.signing = self._signer.signing   # one signing clock for every destination
            self._link_mavs[addr] = mav
        send_to(self.sock, pack_next(msg, mav), addr)

    def _send_all(self, msgs):
        """``msgs`` to the autopilot and to every peer, in that order."""
        for addr in [self.ap_addr] + list(self._peers):
            for msg in msgs:
                self._send(msg, addr)

    def _announce_crash(self):
        msgs = statustexts(self.mav, mavlink2.MAV_SEVERITY_CRITICAL,
                           f"Plant: crashed: {self.world.crash_reason}")
        msgs.append(self.mav.named_value_int_encode(self._time_boot_ms(), b"SIM_CRASH", 1))
        self._send_all(msgs)

    def _time_boot_ms(self) -> int:
        return (self.tick * TICK_US // 1000) & 0xFFFFFFFF

    def _maybe_send_state(self):
        every = max(1, int(round(CONTROL_RATE_HZ / self.state_rate)))
        if self.tick % every:
            return
        msg = self.mav.hil_state_quaternion_encode(self.tick * TICK_US,
                                                   *hil_state_quaternion_fields(self.world.truth()))
        for addr in self._peers:
            self._send(msg, addr)

    def _say(self, text: str):
        print(f"sitl-plant[{self.instance}]: {text}", file=self.log, flush=True)
        if self.topics is not None:
            self.topics.log(text)
