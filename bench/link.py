"""SITL link benchmark: lockstep speed over UDP against a bare pymavlink ping-pong.

Runs, in one go on this machine:

1. floor: two processes ping-pong the link's two messages over loopback UDP with plain
   pymavlink -- the sensor datagram (ODOMETRY + 4 x RAW_RPM, built with pymavlink's
   ``pack``) one way, HIL_ACTUATOR_CONTROLS the other, each decoded with ``parse_buffer`` --
   waiting for datagrams the same way the nodes do (poll ``--spin-us``, then select).
   floor_us = wall us per round trip, the best of three runs of ``--round-trips``.
2. lockstep with zenoh, publishing off and on in the same processes: ``sitl-plant run``
   (lockstep, unpaced) and ``autopilot run`` on free ports, both with a zenoh session
   (``--zenoh-connect`` to a router this script runs on a free loopback TCP port, with a
   subscriber that receives every sample: see :class:`Router`); this script arms, takes off
   to hover, then measures ``--pairs`` pairs of windows of ``--window-s`` wall seconds, in
   one window of a pair every topic of both nodes at 0 Hz (off: the session open, nothing
   published), in the other at ``--rate-hz`` (on: the default 50 Hz), switched by PARAM_SETs
   of the rate parameters at a step boundary, ``--settle-s`` before the window; the order
   alternates (off-on, on-off: ABBA), so that slow drifts of the machine's load cancel, and
   both arms share one set of processes, their caches and their scheduler placement. A
   window's step_us is its wall us per control step (the plant's SIM_TICK read at both ends).

Prints (last lines): ``lockstep_rtf=... floor_us=... step_us=... ratio=step_us/floor_us``
(step_us: the median window, publishing off), then ``step_us=... step_us_zenoh=...
zenoh_overhead_pct=M [LO, HI]`` (the medians of the windows off and on; M the median over the
pairs of step_on / step_off - 1, in %, and [LO, HI] its 95 % bootstrap percentile interval,
resampling the pairs), ``samples_per_wall_s=... delivered_pct=...`` (the samples the
subscriber received per wall second of the whole run, and in % of those the nodes put:
samples, a payload holding one or more), then ``samples_per_step=... payloads_per_step=...``
(what both nodes put per step of publishing: a topic's waiting samples go out as one
payload; counted from what the subscriber received after the start-up, every sample being
delivered), then ``publish_us_per_step plant=... autopilot=...``: the CPU time each node spent
in its publish calls per step of publishing (the zenoh_publish_us of its exit counters,
thread CPU time, in the proportion of its samples sent in the windows' span; the steps of the
switches counted half), and ``put_us_per_payload``: of that, the CPU of the batches' puts per
payload (zenoh_flush_us / zenoh_payloads, the whole run). Then the CPU
time of the whole set-up per simulated step, off and on (over all the windows of each arm),
per process (``plant``, ``autopilot``, and ``bench``: this script, with the router and its
subscriber) and by thread group (``main`` the node's loop, zenoh's runtimes ``tx``, ``rx``,
``acc``, ``net``, ``app``, and ``python`` the Python threads), the wakes per step of the same
threads (bench/proc_cpu.py), the difference on - off per thread group, and last
``cpu_us_per_step=... cpu_us_per_step_zenoh=... zenoh_cpu_pct=M [LO, HI]`` (the pairs'
median and interval as above) with the load average.

``--null`` is an A/A check: both windows of a pair off, the same switching: its interval is
the instrument's own spread. ``--batch-ms`` sets both nodes' batch interval. The CPU and wake
figures are what to compare on a shared machine; the wall figures need a quiet one (say the
load average with them). With the default ``--spin-us`` both nodes poll while they wait, so
their loops' CPU is close to the wall time (and work added to one node's step shows twice:
its own CPU and the other's polling); ``--spin-us 0`` (blocking waits) shows the work alone.
A session open with nothing to publish costs nothing measurable (round 4: 0.2 %, separate
runs), so "off" stands for "without zenoh".
"""

from __future__ import annotations

import argparse
import json
import math
import os
import select
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from statistics import median

os.environ["MAVLINK20"] = "1"
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from bench.proc_cpu import CpuMeter, per_step  # noqa: E402

BIN = Path(sys.executable).parent
NAN = float("nan")
KEYS = "ftsitl/*/*/*"
DRAIN_S = 0.02       # the FIFO subscriber empties its channel this often (wall s)
DRAIN_ROOM = 1 << 16  # samples the channel holds (the unpaced lockstep makes ~20000 a second)
RATE_ON_HZ = 50.0    # every topic's rate in the publishing windows: the nodes' default
COV = [NAN] + [0.0] * 20


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def recv(sock, spin_s, timeout=2.0):
    """Poll for spin_s (yielding the CPU between polls), then block in select: the nodes' wait."""
    end = time.monotonic() + spin_s
    while True:
        try:
            return sock.recvfrom(4096)
        except BlockingIOError:
            if time.monotonic() >= end:
                break
            os.sched_yield()
    r, _, _ = select.select([sock], [], [], timeout)
    if not r:
        raise TimeoutError("no answer")
    return sock.recvfrom(4096)


def sensor_datagram(mav, i):
    b = mav.odometry_encode(i * 2000, 1, 1, 1.0, 2.0, -3.0, [0.99, 0.01, 0.02, 0.1], 0.1, 0.2, 0.3,
                            0.01, 0.02, 0.03, COV, COV, 0, 0, 0).pack(mav)
    for k in range(4):
        b += mav.raw_rpm_encode(k, 1890.0 + k).pack(mav)
    return b


def echo(port: int, spin_s: float):
    """The floor's far end: answer each sensor datagram with one HIL_ACTUATOR_CONTROLS."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port))
    s.setblocking(False)
    mav = mavlink2.MAVLink(None, 1, 1)
    p = mavlink2.MAVLink(None)
    p.robust_parsing = True
    while True:
        data, addr = recv(s, spin_s, timeout=10.0)
        msgs = p.parse_buffer(data)
        if not msgs or msgs[0].get_type() != "ODOMETRY":
            return
        s.sendto(mav.hil_actuator_controls_encode(msgs[0].time_usec, [0.5, 0.5, 0.5, 0.5] + [0.0] * 12,
                                                  128, 1).pack(mav), addr)


def floor(n: int, spin_s: float) -> float:
    port = free_port()
    child = subprocess.Popen([sys.executable, __file__, "--echo", str(port), "--spin-us", str(spin_s * 1e6)])
    try:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.setblocking(False)
        mav = mavlink2.MAVLink(None, 1, 25)
        p = mavlink2.MAVLink(None)
        p.robust_parsing = True
        dest = ("127.0.0.1", port)
        for i in range(200):   # until the child is up
            s.sendto(sensor_datagram(mav, i), dest)
            try:
                recv(s, 0.0, timeout=0.1)
                break
            except TimeoutError:
                continue
        best = math.inf
        for rep in range(3):
            t0 = time.perf_counter()
            for i in range(n):
                s.sendto(sensor_datagram(mav, i), dest)
                data, _ = recv(s, spin_s)
                msgs = p.parse_buffer(data)
                assert msgs and msgs[0].get_type() == "HIL_ACTUATOR_CONTROLS"
            best = min(best, (time.perf_counter() - t0) / n * 1e6)
        s.sendto(b"\x00", dest)
        return best
    finally:
        try:
            child.wait(timeout=5)
        except subprocess.TimeoutExpired:
            child.kill()


class Gcs:
    def __init__(self, port):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.05)
        self.mav = mavlink2.MAVLink(None, 255, 190)
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True
        self.ap = None

    def pump(self, until, deadline):
        while time.monotonic() < deadline:
            try:
                data, addr = self.sock.recvfrom(4096)
            except socket.timeout:
                continue
            for m in self.parser.parse_buffer(data) or []:
                if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                    self.ap = addr
                if until(m):
                    return m
        raise TimeoutError("no expected message")

    def drain(self, seconds):
        try:
            self.pump(lambda m: False, time.monotonic() + seconds)
        except TimeoutError:
            pass

    def send(self, msg, addr):
        self.sock.sendto(msg.pack(self.mav), addr)

    def command(self, cmd, *params, timeout=5.0):
        ps = list(params) + [NAN] * (7 - len(params))
        end = time.monotonic() + timeout
        while True:
            self.send(self.mav.command_long_encode(1, 1, cmd, 0, *ps), self.ap)
            try:
                ack = self.pump(lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd,
                                min(end, time.monotonic() + 0.5))
                return ack.result
            except TimeoutError:
                if time.monotonic() > end:
                    raise


def read_tick(gcs, plant, tries: int = 3):
    """(the plant's SIM_TICK, wall time of its answer); asked again after 1 s without one (a
    loaded machine may drop a datagram)."""
    for k in range(tries):
        gcs.send(gcs.mav.param_request_read_encode(1, 25, b"SIM_TICK", -1), plant)
        try:
            m = gcs.pump(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "SIM_TICK",
                         time.monotonic() + 1)
            return int(m.param_value), time.monotonic()
        except TimeoutError:
            if k == tries - 1:
                raise


@dataclass
class Window:
    """One measured window of a running lockstep: wall us per control step, the steps, and the
    CPU ns and wakes of each process's thread groups over it (bench/proc_cpu.py)."""

    step_us: float
    ticks: int
    cpu: dict
    wakes: dict


class Vehicle:
    """``sitl-plant run`` (lockstep, unpaced) and ``autopilot run`` on free ports, armed and
    hovering at 2 m; ``zenoh_ep``: both connect to that router and publish (None: no session);
    ``batch_ms``, ``rate_hz``: both nodes' batch interval and every topic's rate at start (None:
    the nodes' defaults). :meth:`set_rates` switches every topic's rate of both nodes at a step
    boundary (PARAM_SETs), :meth:`window` measures; :meth:`close` stops both and returns their
    exit counters."""

    def __init__(self, spin_us: float, zenoh_ep: str | None = None, batch_ms: float | None = None,
                 rate_hz: float | None = None):
        from autopilot.node.topics import TOPICS
        from sitl_plant.sim_params import ZENOH_RATE_PARAMS

        self.rate_params = {**{rate: 1 for _, rate, *_ in TOPICS}, **dict.fromkeys(ZENOH_RATE_PARAMS, 25)}
        pp, ap, gp = free_port(), free_port(), free_port()
        self.gcs = Gcs(gp)
        self.plant_addr = ("127.0.0.1", pp)
        extra = ["--zenoh-connect", zenoh_ep] if zenoh_ep else []
        batch = {"ZEN_BATCH_MS": batch_ms} if batch_ms is not None else {}
        ap_extra = [a for k, v in batch.items() for a in ("--param", f"{k}={v:g}")]
        self.plant = subprocess.Popen([str(BIN / "sitl-plant"), "run", "--port", str(pp), "--autopilot-port",
                                       str(ap), "--seed", "1", "--spin-us", str(spin_us)] + extra,
                                      stderr=subprocess.PIPE, text=True)
        self.pilot = subprocess.Popen([str(BIN / "autopilot"), "run", "--sim-port", str(ap), "--plant-port",
                                       str(pp), "--gcs-port", str(gp), "--spin-us", str(spin_us)]
                                      + extra + ap_extra, stderr=subprocess.PIPE, text=True)
        self.stats: dict = {}
        try:
            gcs = self.gcs
            gcs.pump(lambda m: m.get_type() == "SYS_STATUS" and m.onboard_control_sensors_health & 1,
                     time.monotonic() + 60)
            if batch_ms is not None:
                self.set_params({"SIM_ZEN_BATCH": (25, batch_ms)})
            if rate_hz is not None:
                self.set_rates(rate_hz)
            assert gcs.command(400, 1) == 0, "arm refused"
            assert gcs.command(22, NAN, NAN, NAN, NAN, NAN, NAN, 2.0) == 0, "takeoff refused"
            gcs.pump(lambda m: m.get_type() == "STATUSTEXT" and "Takeoff complete" in m.text,
                     time.monotonic() + 30)
            self.alt = -gcs.pump(lambda m: m.get_type() == "LOCAL_POSITION_NED", time.monotonic() + 2).z
        except BaseException:
            self.close()
            raise
        self.meter = CpuMeter({"plant": self.plant.pid, "autopilot": self.pilot.pid, "bench": os.getpid()})
        self.tick = read_tick(self.gcs, self.plant_addr)[0]

    def set_params(self, values: dict, timeout: float = 10.0) -> None:
        """PARAM_SET of each ``name: (component, value)`` (the plant's, 25, through the
        autopilot), all sent first, then each echo awaited (a missing one sent again after 1 s:
        the autopilot's budget per ground-station address may drop a burst)."""
        gcs, end = self.gcs, time.monotonic() + timeout
        todo = dict(values)
        while todo:
            for name, (comp, value) in todo.items():
                gcs.send(gcs.mav.param_set_encode(1, comp, name.encode(), value, 9), gcs.ap)
            seen = lambda m: (m.get_type() == "PARAM_VALUE" and m.param_id in todo
                              and abs(m.param_value - todo[m.param_id][1]) < 1e-3)
            retry = time.monotonic() + 1.0
            while todo and time.monotonic() < retry:
                try:
                    todo.pop(gcs.pump(seen, retry).param_id)
                except TimeoutError:
                    break
            if todo and time.monotonic() > end:
                raise TimeoutError(f"no echo of {sorted(todo)}")

    def set_rates(self, hz: float) -> None:
        """Every zenoh topic of both nodes at ``hz`` (0: off, the session left open)."""
        self.set_params({name: (comp, hz) for name, comp in self.rate_params.items()})

    def window(self, seconds: float) -> Window:
        """Measure ``seconds`` of wall time from now (telemetry read meanwhile, so the GCS socket
        never overflows): the plant's SIM_TICK at both ends, CPU time of every thread."""
        k1, w1 = read_tick(self.gcs, self.plant_addr)
        self.meter.mark()
        self.gcs.drain(seconds)
        k2, w2 = read_tick(self.gcs, self.plant_addr)
        cpu = self.meter.since()
        self.tick = k2
        return Window((w2 - w1) / (k2 - k1) * 1e6, k2 - k1, cpu, self.meter.wakes)

    def close(self) -> dict:
        """Stop both nodes; {"plant": ..., "autopilot": ...} of their exit counters."""
        for p in (self.plant, self.pilot):
            p.send_signal(2)
        for name, p in (("plant", self.plant), ("autopilot", self.pilot)):
            try:
                self.stats[name] = node_stats(p.communicate(timeout=5)[1], name)
            except subprocess.TimeoutExpired:
                p.kill()
        return self.stats


def node_stats(stderr: str, name: str) -> dict:
    """The ``{"<name>_stats": {...}}`` line a node prints at exit (empty when absent)."""
    for line in reversed(stderr.splitlines()):
        if line.startswith('{"' + name + '_stats"'):
            return json.loads(line)[name + "_stats"]
    return {}


def sample_sizes(sysid: int = 1) -> dict:
    """key -> bytes per sample of every topic the two nodes of vehicle ``sysid`` publish (a
    payload holds one or more samples back to back: its length / this)."""
    from autopilot.node.topics import LOG_MESSAGE as AP_LOG
    from autopilot.node.topics import SCHEMAS as AP
    from ftsitl.topics.schema import topic_key
    from sitl_plant.node.topics import LOG_MESSAGE as PLANT_LOG
    from sitl_plant.node.topics import SCHEMAS as PLANT

    return {topic_key(sysid, s.component, s.name): s.size
            for s in (*AP.values(), AP_LOG, *PLANT.values(), PLANT_LOG)}


class Router:
    """A zenoh router on a free loopback TCP port and a subscriber that receives every sample.

    ``subscriber`` "fifo" (the default): the samples queue in a FIFO channel
    (``zenoh.handlers.FifoChannel``, room for DRAIN_ROOM) that a thread of this process empties
    every DRAIN_S of wall time, so the subscriber's Python thread wakes 50 times a second
    rather than for every few samples; it still receives every sample (a full channel would
    push back on the router, and the publishers would drop: ``delivered_pct`` shows it).
    "callback": a Python callback per payload, zenoh's callback thread waking for each batch.
    ``samples`` counts samples, not payloads: a payload's length over its topic's sample size
    (:func:`sample_sizes`; ``payloads`` counts the payloads).
    """

    def __init__(self, subscriber: str = "fifo"):
        import threading

        import zenoh

        from ftsitl.topics.bus import ZenohSpec, open_session

        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            self.endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
        self.session = open_session(ZenohSpec("router", listen=(self.endpoint,)))
        self.samples = self.payloads = 0
        self.by_component: dict[str, int] = {}   # samples received per component (autopilot, plant)
        self._sizes = sample_sizes()
        self._stop = threading.Event()
        self._drainer = None
        if subscriber == "callback":
            self.sub = self.session.declare_subscriber(KEYS, self._count)
        else:
            self.sub = self.session.declare_subscriber(KEYS, zenoh.handlers.FifoChannel(DRAIN_ROOM))
            self._drainer = threading.Thread(target=self._drain, name="bench-subscriber", daemon=True)
            self._drainer.start()

    def _count(self, sample):
        self.payloads += 1
        key = str(sample.key_expr)
        n = max(1, len(sample.payload.to_bytes()) // self._sizes.get(key, 1 << 30))
        self.samples += n
        component = key.split("/")[2]
        self.by_component[component] = self.by_component.get(component, 0) + n

    def _drain(self):
        try_recv = self.sub.try_recv
        while True:
            stop = self._stop.wait(DRAIN_S)
            try:
                while (sample := try_recv()) is not None:
                    self._count(sample)
            except Exception:   # the channel closed with the session
                return
            if stop:
                return

    def count(self) -> int:
        """The samples received so far (after two drains: what was queued is counted)."""
        if self._drainer is not None:
            time.sleep(2 * DRAIN_S)
        return self.samples

    def close(self):
        self._stop.set()
        if self._drainer is not None:
            self._drainer.join(timeout=2)
        self.sub.undeclare()
        self.session.close()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pairs", type=int, default=24, help="interleaved window pairs, publishing off / on")
    ap.add_argument("--window-s", type=float, default=0.4, help="wall seconds of each measured window")
    ap.add_argument("--settle-s", type=float, default=0.15,
                    help="wall seconds between a switch of the rates and its window")
    ap.add_argument("--round-trips", type=int, default=5000, help="floor round trips per repetition")
    ap.add_argument("--spin-us", type=float, default=300.0, help="poll window of both measurements")
    ap.add_argument("--subscriber", choices=("fifo", "callback"), default="fifo",
                    help="how the bench's subscriber takes the samples (see Router)")
    ap.add_argument("--batch-ms", type=float, default=None,
                    help="ZEN_BATCH_MS and SIM_ZEN_BATCH of both nodes (default: theirs, 100 ms)")
    ap.add_argument("--rate-hz", type=float, default=RATE_ON_HZ,
                    help="every topic's rate, both nodes, in the publishing windows (default: 50 Hz)")
    ap.add_argument("--null", action="store_true",
                    help="an A/A check: both arms off (the same switching), the instrument's own spread")
    ap.add_argument("--echo", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.echo:
        echo(args.echo, args.spin_us * 1e-6)
        return 0
    floor_us = floor(args.round_trips, args.spin_us * 1e-6)
    blocking_us = floor(args.round_trips // 2, 0.0)
    on_hz = 0.0 if args.null else args.rate_hz
    pairs = []        # (off window, on window)
    steps_on = 0.0    # control steps with publishing on, those of the switches counted half
    router = Router(args.subscriber)
    t_start = time.monotonic()
    try:
        vehicle = Vehicle(args.spin_us, router.endpoint, args.batch_ms, 0.0)
        router.count()
        start = dict(router.by_component), router.payloads   # what came before the windows (start-up)
        try:
            for i in range(max(1, args.pairs)):
                pair = {}
                for on in ((False, True) if i % 2 == 0 else (True, False)):   # ABBA: drifts cancel
                    before = vehicle.tick
                    vehicle.set_rates(on_hz if on else 0.0)
                    switched = read_tick(vehicle.gcs, vehicle.plant_addr)[0]
                    vehicle.gcs.drain(args.settle_s)
                    pair[on] = vehicle.window(args.window_s)
                    # a switch publishes part of its steps (its topics one PARAM_SET at a time): half
                    steps_on += (vehicle.tick - switched if on else 0) + (switched - before) / 2
                pairs.append((pair[False], pair[True]))
            vehicle.set_rates(0.0)
        finally:
            stats = vehicle.close()
        received, wall = router.count(), time.monotonic() - t_start
        span = {k: n - start[0].get(k, 0) for k, n in router.by_component.items()}
        span_payloads = router.payloads - start[1]
    finally:
        router.close()
    alt = vehicle.alt
    published = sum(s.get("zenoh_published", 0) for s in stats.values())
    # the nodes' publish CPU of the windows' span: their whole run's, in the proportion of its samples
    # (they publish at start-up too, before the first switch)
    publish_us = {k: s.get("zenoh_publish_us", 0.0) * span.get(k, 0) / max(1, s.get("zenoh_published", 0))
                  / max(1, steps_on) for k, s in stats.items()}
    off = [p[0] for p in pairs]
    on = [p[1] for p in pairs]
    step_us, step_z = median([w.step_us for w in off]), median([w.step_us for w in on])
    wall_pct = [100 * (b.step_us / a.step_us - 1) for a, b in pairs]
    cpu_pct = [100 * (cpu_total(per_step(b.cpu, b.ticks, 1e-3))
                      / cpu_total(per_step(a.cpu, a.ticks, 1e-3)) - 1) for a, b in pairs]
    cpu, cpu_z = pooled_cpu(off), pooled_cpu(on)
    wakes_z = per_step(summed([w.wakes for w in on]), sum(w.ticks for w in on))
    print(f"floor with blocking waits (no polling): {blocking_us:.1f} us per round trip")
    print(f"lockstep hover at {alt:.2f} m on {os.cpu_count()} cpus, one set of processes with a zenoh "
          f"session: {len(pairs)} pairs of {args.window_s:g} s windows, publishing off / on "
          f"({'A/A check: both off' if args.null else f'{on_hz:g} Hz'}), alternating ABBA")
    print("step_us off: " + " ".join(f"{w.step_us:.1f}" for w in off))
    print("step_us on:  " + " ".join(f"{w.step_us:.1f}" for w in on))
    print(f"lockstep_rtf={2000.0 / step_us:.2f} floor_us={floor_us:.1f} step_us={step_us:.1f} "
          f"ratio={step_us / floor_us:.2f}")
    lo, hi = bootstrap_median(wall_pct)
    print(f"step_us={step_us:.1f} step_us_zenoh={step_z:.1f} zenoh_overhead_pct={median(wall_pct):.1f} "
          f"[{lo:.1f}, {hi:.1f}] (median of the pairs' overheads, 95 % bootstrap interval) "
          f"samples_per_wall_s={received / wall:.0f} delivered_pct={100 * received / max(1, published):.1f} "
          f"(subscriber: {args.subscriber})")
    print(f"samples_per_step={sum(span.values()) / max(1, steps_on):.3f} "
          f"payloads_per_step={span_payloads / max(1, steps_on):.3f} "
          "(both nodes, received, per step of publishing)")
    print("publish_us_per_step " + " ".join(f"{k}={v:.2f}" for k, v in sorted(publish_us.items()))
          + f" (of step_us={step_us:.1f}: {100 * sum(publish_us.values()) / step_us:.1f} %)")
    put_us = {k: s.get("zenoh_flush_us", 0.0) / max(1, s.get("zenoh_payloads", 0)) for k, s in stats.items()}
    print("put_us_per_payload " + " ".join(f"{k}={v:.2f}" for k, v in sorted(put_us.items()))
          + " (the batches' puts: CPU of the node's loop per payload put, whole run)")
    for label, c in (("off", cpu), ("on", cpu_z)):
        print(f"cpu_us_per_step publishing {label}: "
              + " ".join(f"{k}={sum(v.values()):.1f}" for k, v in c.items()) + f" total={cpu_total(c):.1f}")
    for label, c in (("cpu_us_per_step", cpu_z), ("wakes_per_step", wakes_z)):
        print(f"{label} by thread, publishing on: "
              + "; ".join(f"{k} " + " ".join(f"{g}={u:.2f}" for g, u in sorted(v.items(), key=lambda x: -x[1])
                                             if u >= 0.01) for k, v in c.items()))
    print("cpu_us_per_step by thread, on - off: "
          + "; ".join(f"{k} " + " ".join(f"{g}={u - cpu.get(k, {}).get(g, 0.0):+.2f}" for g, u in
                                         sorted(v.items(), key=lambda x: -x[1]) if u >= 0.01)
                      for k, v in cpu_z.items()))
    lo, hi = bootstrap_median(cpu_pct)
    print(f"cpu_us_per_step={cpu_total(cpu):.1f} cpu_us_per_step_zenoh={cpu_total(cpu_z):.1f} "
          f"zenoh_cpu_pct={median(cpu_pct):.1f} [{lo:.1f}, {hi:.1f}] (spin_us={args.spin_us:g}; "
          f"load {' '.join(f'{x:.2f}' for x in os.getloadavg())})")
    return 0


def bootstrap_median(xs, n: int = 4000, level: float = 0.95, seed: int = 1) -> tuple[float, float]:
    """The percentile interval (``level``) of the median of ``xs``, from ``n`` resamples."""
    import random

    rng = random.Random(seed)
    meds = sorted(median(rng.choices(xs, k=len(xs))) for _ in range(n))
    return meds[int((1 - level) / 2 * n)], meds[min(n - 1, int((1 + level) / 2 * n))]


def summed(dicts) -> dict:
    """{name: {group: sum}} of several {name: {group: count}}."""
    out: dict = {}
    for d in dicts:
        for name, groups in d.items():
            o = out.setdefault(name, {})
            for g, v in groups.items():
                o[g] = o.get(g, 0) + v
    return out


def pooled_cpu(windows) -> dict:
    """CPU us per step of each process and thread group over ``windows`` together."""
    return per_step(summed([w.cpu for w in windows]), sum(w.ticks for w in windows), 1e-3)


def cpu_total(cpu: dict) -> float:
    """CPU us per step of every process and thread of a run (see :func:`lockstep`)."""
    return sum(sum(v.values()) for v in cpu.values())


if __name__ == "__main__":
    sys.exit(main())
