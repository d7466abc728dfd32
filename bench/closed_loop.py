"""In-process closed-loop speed: plant + wire boundary + autopilot, paper sudden-failure scenario.

Prints, as its last line:
    inproc_rtf=<sim seconds per wall second> step_us=<wall us per control step>
measured on the compiled in-process loop (groundstation.harness.scenario.inproc.run_inproc),
after one warm-up run (numba compilation and caches).  Also prints the same for the
step-by-step reference path (one Python call per kernel), for comparison.
Target (issue 3): inproc_rtf >= 200 on this 2-core machine.
"""
from __future__ import annotations

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from autopilot.core import CONTROL_RATE_HZ  # noqa: E402
from groundstation.harness.scenario.inproc import run_inproc  # noqa: E402
from groundstation.harness.scenario.spec import load_scenario  # noqa: E402

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "paper_sudden_failure.toml"


def measure(sc, repeats: int, **kw):
    rtfs = []
    for _ in range(repeats):
        r = run_inproc(sc, **kw).report
        rtfs.append(r["sim_time_s"] / r["wall_time_s"])
    rtf = statistics.median(rtfs)
    return rtf, 1e6 / (rtf * CONTROL_RATE_HZ), r


def main() -> int:
    sc = load_scenario(SCENARIO)
    run_inproc(sc)                       # warm-up: JIT and caches
    rtf_s, us_s, _ = measure(sc, 1, step_by_step=True)
    rtf, us, rep = measure(sc, 5)
    print(f"scenario {sc.name}: {rep['sim_time_s']:.1f} s simulated, crashed={rep['crashed']}, "
          f"control {CONTROL_RATE_HZ:g} Hz, physics 1000 Hz")
    print(f"step-by-step path: rtf={rtf_s:.1f} step_us={us_s:.2f}")
    print(f"inproc_rtf={rtf:.1f} step_us={us:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
