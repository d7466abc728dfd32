"""Regenerate the robust gain table FT_TAB_R / FT_TAB_K of autopilot/laws/fault_tolerant.py.

    python tools/design_ft_table.py [--r 1.2,2,3,4,6,8,10,13] [--refine 10,13]
                                    [--plants 100] [--seed 0] [--serr 0.12]

The design model and its method: autopilot/laws/ft_design.py (docs/fault_tolerant_law.md).

Prints the rows with their worst and nominal abscissa, then the table in the form
pasted into fault_tolerant.py (columns 0-3 in N m per unit of the design Ixx, the file
divides them by 5.9e-3).  With the defaults stage A takes about 11 minutes on an idle core.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from autopilot.laws import ft_design as fd  # noqa: E402


def _floats(s):
    return [float(v) for v in s.split(",") if v.strip()]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--r", type=_floats, default=[1.2, 2, 3, 4, 6, 8, 10, 13], help="spins |r| [rad/s]")
    ap.add_argument("--refine", type=_floats, default=[10, 13],
                    help="rows designed by stage B from the stage-A rows (empty: none)")
    ap.add_argument("--plants", type=int, default=100, help="random plant draws (+24 corners)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the plant draws")
    ap.add_argument("--serr", type=float, default=0.12, help="inertia common-factor uncertainty")
    a = ap.parse_args(argv)
    plants = fd.sample_plants(a.plants, a.seed, serr=a.serr)
    rows = {}
    t_all = time.time()
    for stage in ("A", "B"):
        for r in a.r:
            if (r in a.refine) != (stage == "B"):
                continue
            t0 = time.time()
            if stage == "A":
                K = fd.design_minimax(r, plants)
            else:
                K = fd.design_penalised(r, plants, [rows[q] for q in sorted(rows)])
            K = np.round(K, 4 if stage == "A" else 5)   # as the shipped rows
            rows[r] = K
            feas = [p for p in plants if fd.feasible(r, p)]
            print(f"r={r:g} stage {stage}: {len(feas)} plants, worst {fd.worst(r, K, feas):+.3f} "
                  f"nominal {fd.abscissa(r, K, fd.NOMINAL, 1):+.3f} 1/s, K {json.dumps(K.tolist())} "
                  f"({time.time() - t0:.0f} s)", flush=True)
    print(f"# {time.time() - t_all:.0f} s; python tools/design_ft_table.py "
          + " ".join(sys.argv[1:] if argv is None else argv))
    rs = sorted(rows)
    print("FT_TAB_R = np.array([" + ", ".join(f"{r:g}" for r in rs) + "])")
    print("FT_TAB_K = np.array([")
    for r in rs:
        print("    [" + ", ".join(f"{v:g}" for v in rows[r]) + "],")
    print("])")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
