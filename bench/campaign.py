"""Campaign throughput: the same envelope flights on a LocalCluster of 1 and of 2 workers.

    python bench/campaign.py [--runs 200] [--spec campaigns/envelope.toml]

Flies the first ``--runs`` runs of the spec twice, into fresh temporary directories, through
:func:`groundstation.harness.campaign.run.run_campaign` (what ``groundstation campaign run``
does, progress bar off), once with ``--workers 1`` and once with ``--workers 2``; checks that
both give the same rows, and prints per worker count the whole wall time (cluster start and
warm-up, flights, summary; the report and figures after it are not counted), its split into
start-up and flying, and flights per second.  Last line::

    flights=N wall_1w_s=.. wall_2w_s=.. flights_per_s=.. speedup=..

where flights_per_s is that of 2 workers and speedup = wall_1w_s / wall_2w_s.  Target
(issue 11), on this 2-core machine: 1,000 envelope flights in under 60 s with 2 workers
(about 35 s of compiled loop) and speedup >= 1.8.  Run it on a quiet machine: other
processes on the cores show up directly in both numbers (``uptime`` is printed first).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from groundstation.harness.campaign.flights import COLUMNS  # noqa: E402
from groundstation.harness.campaign.run import run_campaign  # noqa: E402
from groundstation.harness.campaign.spec import load_campaign  # noqa: E402
from groundstation.harness.campaign.store import RunStore  # noqa: E402


def fly(spec, workers: int, out: Path) -> tuple[dict, list[dict]]:
    s = run_campaign(spec, out, workers=workers, progress=False)
    rows = sorted(RunStore(out / "runs.csv", COLUMNS).open().rows, key=lambda r: r["index"])
    print(f"{workers} worker(s): {s['wall_time_s']:.1f} s wall = {s['startup_s']:.1f} s start-up "
          f"(cluster, warm-up) + {s['flying_s']:.1f} s flying + the rest; "
          f"{s['flights_this_session'] / s['wall_time_s']:.2f} flights/s; "
          f"survival {s['survived']}/{s['failure_runs']}", flush=True)
    return s, rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--spec", default=str(ROOT / "campaigns" / "envelope.toml"))
    args = ap.parse_args(argv)
    spec = replace(load_campaign(args.spec), runs=args.runs)
    print(f"load average (1, 5, 15 min): {' '.join(f'{x:.2f}' for x in os.getloadavg())}; "
          f"{os.cpu_count()} cores; {spec.runs} runs of {spec.name} (seed {spec.seed})", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench_campaign_") as tmp:
        s1, rows1 = fly(spec, 1, Path(tmp) / "w1")
        s2, rows2 = fly(spec, 2, Path(tmp) / "w2")
    if rows1 != rows2:
        print("error: 1 and 2 workers gave different rows", file=sys.stderr)
        return 1
    w1, w2 = s1["wall_time_s"], s2["wall_time_s"]
    print(f"flying only: speedup {s1['flying_s'] / s2['flying_s']:.2f}; load average after: "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"flights={spec.runs} wall_1w_s={w1:.2f} wall_2w_s={w2:.2f} flights_per_s={spec.runs / w2:.2f} "
          f"speedup={w1 / w2:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
