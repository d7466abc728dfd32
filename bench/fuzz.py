"""The fuzzer at full size (issue 14): at least 100,000 hypothesis-driven datagrams over every
message the autopilot and the plant handle, to all four ports of a vehicle flying its mission
with a signing key (``groundstation/harness/stress/fuzz.py`` says what is drawn and judged).

    python bench/fuzz.py [--datagrams N] [--loops L] [--speed F] [--out DIR]

Prints the counts as JSON, then one line: ``datagrams=... deaths=... nan=... stalls_0_5s=...
still_flying=... completed=...``. Exit status 1 when a process died, a NaN was found, a
parameter or the mission changed, a stall exceeded 0.5 s or the mission did not complete.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from groundstation.harness.stress.fuzz import run  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--datagrams", type=int, default=100_000)
    p.add_argument("--loops", type=int, default=40, help="squares in the mission (it must outlast the fuzz)")
    p.add_argument("--speed", type=float, default=2.0, help="lockstep pace, x real time")
    p.add_argument("--rate", type=float, default=2500.0, help="datagrams per second at most")
    p.add_argument("--seed", type=int, default=14)
    p.add_argument("--out", help="keep the logs there (default: a temporary directory)")
    a = p.parse_args(argv)
    r = run(a.datagrams, seed=a.seed, tmp=a.out, speed=a.speed, loops=a.loops, rate=a.rate)
    print(json.dumps(dataclasses.asdict(r), indent=1))
    nan = sum(v for v in r.nan_found.values() if v > 0) + sum(1 for v in r.nan_found.values() if v < 0)
    ok = (r.deaths == 0 and nan == 0 and not r.params_changed and r.mission_unchanged
          and r.stalls_over_0_5s == 0 and r.completed and r.still_flying_after_fuzz)
    print(f"datagrams={r.datagrams} deaths={r.deaths} nan={nan} params_changed={len(r.params_changed)} "
          f"mission_unchanged={r.mission_unchanged} stalls_0_1s={r.stalls_over_0_1s} "
          f"stalls_0_5s={r.stalls_over_0_5s} max_wait_s={r.answer_wait_max_s} "
          f"still_flying={r.still_flying_after_fuzz} completed={r.completed}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
