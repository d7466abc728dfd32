"""The fault-tolerant law's share of a campaign's outcome (issue 13), from its runs.csv.

    python tools/ft_campaign_split.py DIR

Prints, over the failure runs of the campaign in DIR: survival with Wilson's 95 % interval,
crashes, FDD false alarms (switch before the failure), wrong rotor, missed; then over the
flights whose detection was correct (the right rotor, after the failure), what the law
controls: crashes, fly-aways (max deviation > 10 m), deviation > 3 m, the max deviation's
p50 / p90 / max, and the same split by model error (RMSE 5-20 s mean over the flights that
have one).  A crashed flight without a max deviation counts as 1,000 m.
"""
from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from groundstation.harness.campaign.store import decode  # noqa: E402
from groundstation.harness.campaign.summary import wilson  # noqa: E402

FLYAWAY_M = 10.0


def _dev(rows):
    return np.array([r["max_dev_m"] if r["max_dev_m"] is not None else 1e3 for r in rows])


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    with open(Path(args[0]) / "runs.csv", newline="") as fh:
        rows = [{k: decode(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    fail = [r for r in rows if r["failure"]]
    if not fail:
        print("no failure runs")
        return 1
    n, k = len(fail), sum(bool(r["survived"]) for r in fail)
    lo, hi = wilson(k, n)
    print(f"failure flights {n}  survived {k} = {100 * k / n:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]")
    print(f"crashed {sum(bool(r['crashed']) for r in fail)}"
          f"  false alarms {sum(bool(r['early_switch']) for r in fail)}"
          f"  wrong rotor {sum(bool(r['wrong_rotor']) for r in fail)}"
          f"  missed {sum(r['fdd_switch_s'] is None for r in fail)}")
    c = [r for r in fail
         if r["fdd_switch_s"] is not None and not r["early_switch"] and r["fdd_motor"] == r["rotor"]]
    groups = [("correct detections", c)] + [
        (f"  e = {e}", [r for r in c if abs(r["model_error"] - e) < 1e-9])
        for e in sorted({r["model_error"] for r in c})]
    for label, g in groups:
        if not g:
            continue
        d = _dev(g)
        rm = [r["pos_rmse_5_20_m"] for r in g if r["pos_rmse_5_20_m"] is not None]
        print(f"{label}: {len(g)}  crashed {sum(bool(r['crashed']) for r in g)}"
              f"  fly-away {int((d > FLYAWAY_M).sum())}"
              f"  dev>3m {int((d > 3.0).sum())}  survived {sum(bool(r['survived']) for r in g)}"
              f"  max dev p50 {np.percentile(d, 50):.2f} p90 {np.percentile(d, 90):.2f} max {d.max():.2f} m"
              f"  RMSE5-20 mean {np.mean(rm) if rm else float('nan'):.3f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
