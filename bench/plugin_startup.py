"""Start-up of a ready SITL vehicle, as the pytest plugin's ``sitl_vehicle`` fixture does it.

Each run: ``SitlVehicle(...).start()`` (spawn the autopilot and the plant on free loopback
ports, wait for the autopilot's HEARTBEAT and its pre-arm health bit), timed on the wall
clock from the call to ready, then ``stop()``. The first run warms numba's kernel cache
(``ftsitl.kernel_cache``) if it is cold and is reported apart; the others are the figure
of issue 17 (target: under 3 s with a warm cache).

    python bench/plugin_startup.py [--runs 7] [--params]

``--params`` also applies a SIM_* parameter (the plant then starts held before its first
tick until it has it). Prints one line per run, then (last line):
``startup_median_s=... startup_max_s=... runs=N warm_up_s=...``.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from groundstation.harness.vehicle import SitlVehicle  # noqa: E402

TARGET_S = 3.0


def start_once(workdir: Path, params: dict) -> tuple[float, float]:
    """(wall s from the call to ready, wall s to stop)."""
    t0 = time.monotonic()
    v = SitlVehicle(workdir, params=params, die_with_parent=True)
    try:
        v.start()
        ready = time.monotonic() - t0
    finally:
        t1 = time.monotonic()
        v.stop()
    return ready, time.monotonic() - t1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7, help="timed runs after the warm-up (default 7)")
    ap.add_argument("--params", action="store_true", help="apply SIM_WIND_TURB = 0.02 at start")
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error("--runs must be >= 1")
    params = {"SIM_WIND_TURB": 0.02} if args.params else {}
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    print(f"plugin start-up: {args.runs} runs after one warm-up, params {params or 'none'}, "
          f"load average {load:.2f} before")
    with tempfile.TemporaryDirectory(prefix="ftsitl-bench-") as tmp:
        warm, _ = start_once(Path(tmp) / "warm-up", params)
        print(f"  warm-up  ready in {warm:6.2f} s (compiles the kernels when the cache is cold)")
        times = []
        for i in range(args.runs):
            ready, stop = start_once(Path(tmp) / f"run{i}", params)
            times.append(ready)
            print(f"  run {i + 1:<3}  ready in {ready:6.2f} s, stopped in {stop:4.2f} s")
    med, worst = statistics.median(times), max(times)
    verdict = "under" if worst < TARGET_S else "NOT under"
    print(f"median {med:.2f} s, max {worst:.2f} s: {verdict} the {TARGET_S:g} s target")
    print(f"startup_median_s={med:.2f} startup_max_s={worst:.2f} runs={len(times)} warm_up_s={warm:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
