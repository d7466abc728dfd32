"""The autopilot's zenoh topics without the lockstep: CPU time and wakes per step of the publisher
and of a router with its subscriber, to compare zenoh settings quickly (docs/zenoh.md, "Cost").

This process steps an :class:`autopilot.vehicle.Autopilot` (on the ground, disarmed: the step
is cheap, so the publishing stands out) and publishes its topics at the default rates (50 Hz
each: seven samples every ten steps) to a zenoh router in a child process, whose subscriber
counts every sample; every ten steps it sleeps ``--idle-us`` (the lockstep's wait for the
plant, when zenoh's threads run). It prints the CPU us and the wakes per step of each thread
group of both processes (bench/proc_cpu.py), and the samples published and received.

    python bench/zenoh_publish.py                           # the default settings
    python bench/zenoh_publish.py --config lowlatency.json5 # a zenoh configuration for both
    ZENOH_RUNTIME='(rx: (handover: app))' python bench/zenoh_publish.py   # zenoh's runtimes
    python bench/zenoh_publish.py --python-only             # the Python side alone, no zenoh

``--python-only``: no zenoh at all, a session that drops every put: the CPU us per step of the
same loop with the topics and without them (the step alone), alternating ``--repeats`` times,
and their difference (the best of each): what the publishing costs the node's Python loop.

The figures are CPU time on this machine: repeat and alternate runs on a shared one.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
import numpy as np  # noqa: E402

from autopilot.node.topics import AutopilotTopics  # noqa: E402
from autopilot.vehicle import Autopilot  # noqa: E402
from bench.proc_cpu import CpuMeter, per_step  # noqa: E402
from ftsitl.topics.bus import ZenohSpec  # noqa: E402

ROUTER = """
import sys, threading, time, zenoh
sys.path.insert(0, {root!r})
from ftsitl.topics.bus import ZenohSpec, open_session
s = open_session(ZenohSpec("router", listen=({ep!r},), config_file={config!r}))
n = [0]
if {fifo!r}:
    sub = s.declare_subscriber("ftsitl/*/*/*", zenoh.handlers.FifoChannel(1 << 16))
    def drain():
        while True:
            time.sleep(0.02)
            try:
                while sub.try_recv() is not None:
                    n[0] += 1
            except Exception:
                return
    threading.Thread(target=drain, daemon=True).start()
else:
    sub = s.declare_subscriber("ftsitl/*/*/*", lambda sample: n.__setitem__(0, n[0] + 1))
print("ready", flush=True)
sys.stdin.readline()
time.sleep(0.1)
print(n[0], flush=True)
s.close()
"""


class NoSession:
    """Stands for a zenoh session: publishers and queryables that do nothing."""

    def put(self, payload):
        pass

    def undeclare(self):
        pass

    def declare_publisher(self, key, **kw):
        return self

    def declare_queryable(self, key, callback):
        return self


def python_only(steps: int, idle_us: float, repeats: int) -> None:
    """CPU us per step of the loop with and without the topics (a session that drops all)."""
    vehicle, meas = Autopilot(), np.zeros(16)
    topics = AutopilotTopics(NoSession(), 1, vehicle, lambda: meas)
    t_us = 0

    def fly(n, publish):
        nonlocal t_us
        c0 = time.thread_time()
        for i in range(n):
            t_us += 2000
            vehicle.step(meas)
            if publish:
                topics.publish(t_us)
            if i % 10 == 0:
                time.sleep(idle_us * 1e-6)
        return (time.thread_time() - c0) / n * 1e6
    fly(500, True)
    best = {True: float("inf"), False: float("inf")}
    for _ in range(repeats):
        for publish in (True, False):
            best[publish] = min(best[publish], fly(steps, publish))
    print(f"python_us_per_step with_topics={best[True]:.2f} without={best[False]:.2f} "
          f"publish={best[True] - best[False]:.2f} (best of {repeats}; "
          f"load {' '.join(f'{x:.2f}' for x in os.getloadavg())})")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="measured control steps (default 20000)")
    ap.add_argument("--idle-us", type=float, default=200.0, help="sleep every ten steps, wall us")
    ap.add_argument("--config", help="zenoh configuration file, for both sessions")
    ap.add_argument("--subscriber", choices=("callback", "fifo"), default="callback",
                    help="a Python callback per sample, or a FIFO channel drained every 20 ms")
    ap.add_argument("--python-only", action="store_true", help="no zenoh: the Python side alone (above)")
    ap.add_argument("--repeats", type=int, default=10, help="--python-only: alternations (default 10)")
    args = ap.parse_args(argv)
    if args.python_only:
        python_only(args.steps, args.idle_us, args.repeats)
        return 0
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        ep = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    code = ROUTER.format(root=str(ROOT), ep=ep, config=args.config, fifo=args.subscriber == "fifo")
    router = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              text=True)
    topics = None
    try:
        if router.stdout.readline().strip() != "ready":
            raise SystemExit("the router did not start")
        vehicle, meas, stats = Autopilot(), np.zeros(16), {}
        spec = ZenohSpec("peer", connect=(ep,), config_file=args.config, use_env=False)
        topics = AutopilotTopics.open(spec, 1, vehicle, lambda: meas, stats)
        time.sleep(1.0)   # connected, routes declared
        t_us = 0

        def fly(steps):
            nonlocal t_us
            for i in range(steps):
                t_us += 2000
                vehicle.step(meas)
                topics.publish(t_us)
                if i % 10 == 0:
                    time.sleep(args.idle_us * 1e-6)
        fly(500)
        meter = CpuMeter({"publisher": os.getpid(), "router": router.pid})
        meter.mark()
        published = stats["zenoh_published"]
        fly(args.steps)
        time.sleep(0.3)   # what is queued arrives
        cpu = per_step(meter.since(), args.steps, 1e-3)
        wakes = per_step(meter.wakes, args.steps)
        published = stats["zenoh_published"] - published
        router.stdin.write("\n")
        router.stdin.flush()
        received = int(router.stdout.readline())
    finally:
        if topics is not None:
            topics.close()
        if router.poll() is None:
            try:
                router.stdin.write("\n")
                router.stdin.flush()
            except OSError:
                pass
        router.wait(timeout=10)
    for label, table, fmt in (("cpu_us_per_step", cpu, ".2f"), ("wakes_per_step", wakes, ".3f")):
        print(f"{label}: " + "; ".join(f"{k} " + " ".join(f"{g}={u:{fmt}}" for g, u in sorted(
            v.items(), key=lambda x: -x[1]) if u >= 0.001) for k, v in table.items()))
    total = sum(sum(v.values()) for v in cpu.values())
    print(f"cpu_us_per_step_total={total:.2f} published={published} received_since_start={received} "
          f"(config {args.config or 'default'}, subscriber {args.subscriber}, "
          f"ZENOH_RUNTIME {os.environ.get('ZENOH_RUNTIME', 'unset')}; "
          f"load {' '.join(f'{x:.2f}' for x in os.getloadavg())})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
