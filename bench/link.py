"""SITL link benchmark: lockstep speed over UDP against a bare pymavlink ping-pong.

Runs, in one go on this machine:

1. floor: two processes ping-pong the link's two messages over loopback UDP with plain
   pymavlink -- the sensor datagram (ODOMETRY + 4 x RAW_RPM, built with pymavlink's
   ``pack``) one way, HIL_ACTUATOR_CONTROLS the other, each decoded with ``parse_buffer`` --
   waiting for datagrams the same way the nodes do (poll ``--spin-us``, then select).
   floor_us = wall us per round trip, the best of three runs of ``--round-trips``.
2. lockstep: ``sitl-plant run`` (lockstep, unpaced) and ``autopilot run`` on free ports;
   this script arms, takes off to hover, then reads the plant's SIM_TICK at the start and
   end of three windows over ``--seconds``. step_us = wall us per control step in the best
   window, lockstep_rtf = sim s per wall s in that window (2000 us of sim time per step).

3. the same lockstep with zenoh: both nodes publish their topics at the default rates
   (``--zenoh-connect`` to a router this script runs on a free loopback TCP port, with a
   subscriber that receives every sample: see :class:`Router`), alternating with runs
   without zenoh (``--pairs``, best of each kept). step_us_zenoh / step_us = the cost of the
   topics.

Prints (last lines): ``lockstep_rtf=... floor_us=... step_us=... ratio=step_us/floor_us`` and
``step_us=... step_us_zenoh=... zenoh_overhead_pct=... samples_per_wall_s=... delivered_pct=...``
(the samples the subscriber received per wall second of the zenoh runs, start-up included,
and in % of those the nodes put: samples, a payload holding one or more), then
``samples_per_step=... payloads_per_step=...`` (what both nodes put per step: a topic's waiting
samples go out as one payload), then ``publish_us_per_step plant=... autopilot=...``: the
CPU time each node spent in its publish calls per step over the best zenoh run (the
zenoh_publish_us of its exit counters, thread CPU time). Then the CPU time of the whole
set-up per simulated step, without and with zenoh, per process (``plant``, ``autopilot``, and
``bench``: this script, with the router and its subscriber), by thread group with zenoh
(``main`` the node's loop, zenoh's runtimes ``tx``, ``rx``, ``acc``, ``net``, ``app``, and
``python`` the Python threads), the wakes per step of the same threads (bench/proc_cpu.py),
and last ``cpu_us_per_step=... cpu_us_per_step_zenoh=... zenoh_cpu_pct=...`` with the load
average. Each run's CPU covers its three windows; the run of least total CPU is shown.

``--batch-ms`` and ``--rate-hz`` set both nodes' batch interval and every topic's rate (0: a
session open, nothing published). The CPU and wake figures are what to compare on a shared
machine; the wall figures need a quiet one. With the default ``--spin-us`` both nodes poll
while they wait, so their loops' CPU is close to the wall time; ``--spin-us 0`` (blocking
waits) shows the work alone.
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
from dataclasses import dataclass, field
from pathlib import Path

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
WINDOWS = 3          # both measurements keep their best of three (the machine may be shared)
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
class Run:
    """One lockstep run: the best window's step (wall us) and real-time factor, the height it
    hovered at, and over all its windows the CPU us and the wakes per step of each process's
    thread groups (bench/proc_cpu.py); from the nodes' exit counters the CPU us per step
    their loops spent publishing and the samples they put."""

    rtf: float
    step_us: float
    alt: float
    cpu: dict
    wakes: dict
    publish_us: dict = field(default_factory=dict)
    published: int = 0
    payloads: int = 0
    steps: int = 0


def lockstep(seconds: float, spin_us: float, zenoh_ep: str | None = None, batch_ms: float | None = None,
             rate_hz: float | None = None) -> Run:
    """One run; ``batch_ms``, ``rate_hz``: both nodes' batch interval and every topic's rate
    (None: the nodes' defaults)."""
    from autopilot.node.topics import TOPICS
    from sitl_plant.sim_params import ZENOH_RATE_PARAMS

    pp, ap, gp = free_port(), free_port(), free_port()
    gcs = Gcs(gp)
    env = dict(os.environ)
    extra = ["--zenoh-connect", zenoh_ep] if zenoh_ep else []
    ap_set = {**({"ZEN_BATCH_MS": batch_ms} if batch_ms is not None else {}),
              **({rate: rate_hz for _, rate, *_ in TOPICS} if rate_hz is not None else {})}
    plant_set = {**({"SIM_ZEN_BATCH": batch_ms} if batch_ms is not None else {}),
                 **(dict.fromkeys(ZENOH_RATE_PARAMS, rate_hz) if rate_hz is not None else {})}
    ap_extra = [a for k, v in ap_set.items() for a in ("--param", f"{k}={v:g}")]
    plant = subprocess.Popen([str(BIN / "sitl-plant"), "run", "--port", str(pp), "--autopilot-port", str(ap),
                              "--seed", "1", "--spin-us", str(spin_us)] + extra,
                             stderr=subprocess.PIPE, text=True, env=env)
    pilot = subprocess.Popen([str(BIN / "autopilot"), "run", "--sim-port", str(ap), "--plant-port", str(pp),
                              "--gcs-port", str(gp), "--spin-us", str(spin_us)] + extra + ap_extra,
                             stderr=subprocess.PIPE, text=True, env=env)
    run = None
    try:
        gcs.pump(lambda m: m.get_type() == "SYS_STATUS" and m.onboard_control_sensors_health & 1,
                 time.monotonic() + 60)
        for name, value in plant_set.items():    # the plant's SIM_ZEN_*: PARAM_SETs through the autopilot
            gcs.send(gcs.mav.param_set_encode(1, 25, name.encode(), value, 9), gcs.ap)
            gcs.pump(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name, time.monotonic() + 10)
        assert gcs.command(400, 1) == 0, "arm refused"
        assert gcs.command(22, NAN, NAN, NAN, NAN, NAN, NAN, 2.0) == 0, "takeoff refused"
        gcs.pump(lambda m: m.get_type() == "STATUSTEXT" and "Takeoff complete" in m.text,
                 time.monotonic() + 30)
        plant_addr = ("127.0.0.1", pp)
        best = math.inf
        meter = CpuMeter({"plant": plant.pid, "autopilot": pilot.pid, "bench": os.getpid()})
        k1, w1 = read_tick(gcs, plant_addr)
        k0 = k1
        meter.mark()
        for _ in range(WINDOWS):
            gcs.drain(seconds / WINDOWS)   # keep reading telemetry so the socket buffer never overflows
            k2, w2 = read_tick(gcs, plant_addr)
            best = min(best, (w2 - w1) / (k2 - k1) * 1e6)
            k1, w1 = k2, w2
        cpu = per_step(meter.since(), k1 - k0, 1e-3)
        pos = gcs.pump(lambda m: m.get_type() == "LOCAL_POSITION_NED", time.monotonic() + 2)
        run = Run(2000.0 / best, best, -pos.z, cpu, per_step(meter.wakes, k1 - k0))
        return run
    finally:
        for p in (plant, pilot):
            p.send_signal(2)
        for name, p, steps in (("plant", plant, "ticks"), ("autopilot", pilot, "sensor_steps")):
            try:
                err = p.communicate(timeout=5)[1]
            except subprocess.TimeoutExpired:
                p.kill()
                continue
            stats = node_stats(err, name)
            if run is not None and stats.get(steps):
                run.publish_us[name] = stats.get("zenoh_publish_us", 0.0) / stats[steps]
                run.published += stats.get("zenoh_published", 0)
                run.payloads += stats.get("zenoh_payloads", 0)
                run.steps = max(run.steps, stats[steps])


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
        size = self._sizes.get(str(sample.key_expr), 1 << 30)
        self.samples += max(1, len(sample.payload.to_bytes()) // size)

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
    ap.add_argument("--seconds", type=float, default=5.0, help="wall seconds of lockstep measurement")
    ap.add_argument("--round-trips", type=int, default=5000, help="floor round trips per repetition")
    ap.add_argument("--spin-us", type=float, default=300.0, help="poll window of both measurements")
    ap.add_argument("--pairs", type=int, default=2, help="lockstep runs without / with zenoh, alternating")
    ap.add_argument("--subscriber", choices=("fifo", "callback"), default="fifo",
                    help="how the bench's subscriber takes the samples (see Router)")
    ap.add_argument("--batch-ms", type=float, default=None,
                    help="ZEN_BATCH_MS and SIM_ZEN_BATCH of both nodes (default: theirs, 100 ms)")
    ap.add_argument("--rate-hz", type=float, default=None,
                    help="every topic's rate, both nodes (default: theirs, 50 Hz; 0: a session, no samples)")
    ap.add_argument("--echo", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.echo:
        echo(args.echo, args.spin_us * 1e-6)
        return 0
    floor_us = floor(args.round_trips, args.spin_us * 1e-6)
    blocking_us = floor(args.round_trips // 2, 0.0)
    runs = {False: [], True: []}
    received = []   # samples the subscriber got per zenoh run
    router = Router(args.subscriber)
    try:
        for _ in range(max(1, args.pairs)):
            for with_zenoh in (False, True):
                n0, t0 = router.count(), time.monotonic()
                run = lockstep(args.seconds, args.spin_us, router.endpoint if with_zenoh else None,
                               args.batch_ms, args.rate_hz)
                runs[with_zenoh].append(run)
                if with_zenoh:
                    received.append((router.count() - n0, run.published, time.monotonic() - t0))
    finally:
        router.close()
    plain = min(runs[False], key=lambda r: r.step_us)
    zen = min(runs[True], key=lambda r: r.step_us)
    rtf, step_us, alt, step_z = plain.rtf, plain.step_us, plain.alt, zen.step_us
    costs = zen.publish_us
    rate = received[runs[True].index(zen)][0] / received[runs[True].index(zen)][2]
    cpu = min(runs[False], key=lambda r: cpu_total(r.cpu)).cpu
    cpu_run = min(runs[True], key=lambda r: cpu_total(r.cpu))
    cpu_z, wakes_z = cpu_run.cpu, cpu_run.wakes
    delivered = 100 * sum(r[0] for r in received) / max(1, sum(r[1] for r in received))
    print(f"floor with blocking waits (no polling): {blocking_us:.1f} us per round trip")
    print(f"lockstep hover at {alt:.2f} m for {args.seconds:g} s wall on {os.cpu_count()} cpus; "
          f"best of {len(runs[False])} runs each, without and with zenoh")
    print("step_us without zenoh: " + " ".join(f"{r.step_us:.1f}" for r in runs[False])
          + "; with zenoh: " + " ".join(f"{r.step_us:.1f}" for r in runs[True]))
    print(f"lockstep_rtf={rtf:.2f} floor_us={floor_us:.1f} step_us={step_us:.1f} "
          f"ratio={step_us / floor_us:.2f}")
    print(f"step_us={step_us:.1f} step_us_zenoh={step_z:.1f} "
          f"zenoh_overhead_pct={100 * (step_z / step_us - 1):.1f} samples_per_wall_s={rate:.0f} "
          f"delivered_pct={delivered:.1f} (subscriber: {args.subscriber})")
    print(f"samples_per_step={zen.published / max(1, zen.steps):.3f} "
          f"payloads_per_step={zen.payloads / max(1, zen.steps):.3f} (both nodes, put; the best zenoh run)")
    print("publish_us_per_step " + " ".join(f"{k}={v:.2f}" for k, v in sorted(costs.items()))
          + f" (of step_us={step_us:.1f}: {100 * sum(costs.values()) / step_us:.1f} %)")
    for label, c in (("without zenoh", cpu), ("with zenoh", cpu_z)):
        print(f"cpu_us_per_step {label}: " + " ".join(f"{k}={sum(v.values()):.1f}" for k, v in c.items())
              + f" total={cpu_total(c):.1f}")
    for label, c in (("cpu_us_per_step", cpu_z), ("wakes_per_step", wakes_z)):
        print(f"{label} by thread with zenoh: "
              + "; ".join(f"{k} " + " ".join(f"{g}={u:.2f}" for g, u in sorted(v.items(), key=lambda x: -x[1])
                                             if u >= 0.01) for k, v in c.items()))
    print(f"cpu_us_per_step={cpu_total(cpu):.1f} cpu_us_per_step_zenoh={cpu_total(cpu_z):.1f} "
          f"zenoh_cpu_pct={100 * (cpu_total(cpu_z) / cpu_total(cpu) - 1):.1f} (spin_us={args.spin_us:g}; "
          f"load {' '.join(f'{x:.2f}' for x in os.getloadavg())})")
    return 0


def cpu_total(cpu: dict) -> float:
    """CPU us per step of every process and thread of a run (see :func:`lockstep`)."""
    return sum(sum(v.values()) for v in cpu.values())


if __name__ == "__main__":
    sys.exit(main())
