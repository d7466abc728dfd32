"""What a batch's first zenoh put costs the calling thread, against the idle time before it
(docs/zenoh.md, "Cost", round 6).

A router session with a FIFO subscriber and a peer session connected to it over loopback TCP
(both in this process, the way the nodes and the bench's router are set up); every
``--gap-ms`` the peer puts two 400-byte payloads on two publishers, back to back, and the CPU
time of this thread (``thread_time_ns``) in each put is taken. Prints, for each idle gap (a
sleep, or a busy wait that keeps this thread on its CPU), the median CPU us of the first put
and of the second:

    python bench/zenoh_put_wake.py            # gaps 0, 0.1, 0.5, 2 (a node's batch: 100 ms
                                              # of simulation, ~3-6 ms of the unpaced lockstep), 20 ms

The first put of a burst wakes zenoh's transmit thread (tokio's I/O driver, an eventfd write);
what that costs the caller grows with the time the other thread slept.
"""

from __future__ import annotations

import argparse
import socket
import sys
import time
from pathlib import Path
from statistics import median
from time import thread_time_ns

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from ftsitl.topics.bus import ZenohSpec, open_session  # noqa: E402

PAYLOAD = b"x" * 400


def busy_wait(seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gap-ms", type=float, nargs="+", default=[0.0, 0.1, 0.5, 2.0, 20.0])
    ap.add_argument("--bursts", type=int, default=150, help="bursts of two puts per gap and way of waiting")
    args = ap.parse_args(argv)
    import zenoh

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    router = open_session(ZenohSpec("router", listen=(endpoint,), use_env=False))
    sub = router.declare_subscriber("bench/**", zenoh.handlers.FifoChannel(1 << 16))
    peer = open_session(ZenohSpec("peer", connect=(endpoint,), use_env=False))
    drop = zenoh.CongestionControl.DROP
    pubs = [peer.declare_publisher(f"bench/{i}", congestion_control=drop) for i in range(2)]
    time.sleep(1.0)   # connected, routes declared
    received = 0
    try:
        for gap in args.gap_ms:
            for wait, how in ((time.sleep, "sleep"), (busy_wait, "busy wait")):
                first, second = [], []
                for _ in range(args.bursts):
                    wait(gap * 1e-3)
                    t0 = thread_time_ns()
                    pubs[0].put(PAYLOAD)
                    t1 = thread_time_ns()
                    pubs[1].put(PAYLOAD)
                    t2 = thread_time_ns()
                    first.append((t1 - t0) / 1e3)
                    second.append((t2 - t1) / 1e3)
                    while sub.try_recv() is not None:
                        received += 1
                print(f"gap_ms={gap:g} ({how}): first_put_cpu_us={median(first):.1f} "
                      f"second_put_cpu_us={median(second):.1f}")
        time.sleep(0.2)
        while sub.try_recv() is not None:
            received += 1
    finally:
        peer.close()
        router.close()
    sent = 2 * args.bursts * 2 * len(args.gap_ms)
    print(f"received={received} of {sent}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
