"""The kill matrix at full size (issue 14): kill -9 and SIGSTOP of each process at ``--moments``
random moments of a mission under ``groundstation sitl``'s supervision
(``groundstation/harness/stress/kill.py`` says how each is detected and judged).

    python bench/kill_matrix.py [--moments N] [--seed S] [--speed F] [--out DIR]

Prints one JSON object per cell, then one line per cell: ``process=... signal=...
disturbances=... detect_max_s=... recover_max_s=... restarts=... completed=... hang=...``.
Exit status 1 when a disturbance went undetected for more than 0.5 s, something hung or a
mission did not complete.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import signal
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from groundstation.harness.stress.kill import CASES, run_cell  # noqa: E402

DETECT_S = 0.5


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--moments", type=int, default=20)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--speed", type=float, default=2.0, help="lockstep pace, x real time")
    p.add_argument("--loops", type=int, default=12,
                   help="squares in the mission (it must outlast the moments)")
    p.add_argument("--out", help="keep the logs there (default: temporary directories)")
    a = p.parse_args(argv)
    ok = True
    lines = []
    for i, (process, sig) in enumerate(CASES):
        name = signal.Signals(sig).name
        out = None if a.out is None else Path(a.out) / f"{process}-{name}"
        cell = run_cell(process, sig, moments=a.moments, seed=a.seed + i, tmp=out, speed=a.speed,
                        loops=a.loops)
        print(json.dumps(dataclasses.asdict(cell)))
        recover = [d.recover_s for d in cell.disturbances]
        detect = cell.detect_max_s
        ok &= (cell.completed and cell.hang is None and len(cell.disturbances) == a.moments
               and detect is not None and detect <= DETECT_S)
        recover_max = None if None in recover else max(recover, default=None)
        lines.append(f"process={process} signal={name} disturbances={len(cell.disturbances)} "
                     f"detect_max_s={detect} recover_max_s={recover_max} "
                     f"restarts={cell.restarts} completed={cell.completed} hang={cell.hang}")
    print("\n".join(lines))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
