"""A failure campaign's latency and survival by the lost rotor's share of the thrust at the failure.

    python tools/rotor_share_split.py DIR [--workers N] [--dump CSV]

DIR is a finished ``groundstation campaign run`` output (runs.csv, campaign.json). For every
failure run it flies the run's draw again in process up to the tick before its failure, with
no failure, and reads the rotor speeds the plant logged there: the lost rotor's share is its
thrust over the mean of the four (w_i^2 / mean w^2; 1 is an even split). Then it prints, per
band of that share, the flights, the FDD latency (p50 / max, the share above 5 and 8 ms) and
the flights not survived, and the same by band and noise scale for the latency.

Why: the FDD tells a total loss from a half loss (issue 12) by the loss's signature, which is
proportional to the rotor's thrust (docs/fdd.md). A rotor that carries a third of the mean
thrust (a yaw trim on a draw with uneven rotors, or the paper's torque's yaw part) gives a third
of the signal. The campaign's own columns do not say what the rotor carried.
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
from dataclasses import replace
from multiprocessing import Pool
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from groundstation.harness.campaign.spec import draw, load_campaign, run_scenario  # noqa: E402
from groundstation.harness.campaign.store import decode  # noqa: E402
from groundstation.harness.scenario.inproc import COL, run_inproc  # noqa: E402

BANDS = (0.0, 0.5, 0.7, 0.9, 1.1, 1.3, np.inf)
NOISE_BANDS = (0.0, 1.0, 1.5, 2.01)
W_COLS = [COL[f"w{k}"] for k in range(1, 5)]

_spec = None


def _init(spec):
    global _spec
    _spec = spec


def thrust_share(index: int) -> tuple[int, float]:
    """(index, the lost rotor's thrust over the mean of the four one tick before the failure)."""
    d = draw(_spec, index)
    if not d["failure"]:
        raise ValueError(f"run {index} has no failure")
    rotor = d["rotor"]
    d = dict(d, failure=False, duration_s=d["fail_at"] - 0.002)
    log = run_inproc(run_scenario(_spec, d, _spec.controllers[0])).log
    f = log[-1, W_COLS] ** 2
    return index, float(f[rotor - 1] / f.mean())


def _name(lo, hi):
    return f"{lo:g}-{hi:g}" if np.isfinite(hi) else f">= {lo:g}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--dump", type=Path, help="write index, share, latency, noise, survived")
    args = ap.parse_args(argv)
    meta = json.loads((args.dir / "campaign.json").read_text())
    spec = load_campaign(meta["source"])
    spec = replace(spec, seed=int(meta["identity"]["seed"]))
    if json.loads(json.dumps(spec.identity())) != meta["identity"]:
        print(f"error: {meta['source']} no longer matches {args.dir / 'campaign.json'}", file=sys.stderr)
        return 2
    with open(args.dir / "runs.csv", newline="") as fh:
        rows = {r["index"]: r for r in ({k: decode(v) for k, v in r.items()} for r in csv.DictReader(fh))
                if r["failure"]}
    with Pool(args.workers, initializer=_init, initargs=(spec,)) as pool:
        shares = dict(pool.map(thrust_share, sorted(rows), chunksize=8))
    out = [(i, shares[i], rows[i]["fdd_latency_ms"], rows[i]["noise_scale"], bool(rows[i]["survived"]))
           for i in sorted(rows)]
    if args.dump:
        with open(args.dump, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["index", "share", "fdd_latency_ms", "noise_scale", "survived"])
            w.writerows(out)
    print(f"{len(out)} failure runs of {spec.name} (seed {spec.seed})")
    print("| lost rotor's thrust share | flights | latency p50 / max [ms] | > 5 ms | > 8 ms | not survived |")
    print("| --- | --- | --- | --- | --- | --- |")
    for lo, hi in zip(BANDS[:-1], BANDS[1:]):
        sel = [o for o in out if lo <= o[1] < hi]
        if not sel:
            continue
        lat = np.array([o[2] if o[2] is not None else np.nan for o in sel])
        lost = sum(not o[4] for o in sel)
        print(f"| {_name(lo, hi)} | {len(sel)} | {np.nanmedian(lat):g} / {np.nanmax(lat):g} | "
              f"{np.sum(lat > 5)} | {np.sum(lat > 8)} | {lost} ({100 * lost / len(sel):.1f} %) |")
    print("\nlatency > 5 ms / flights, by share (rows) and noise scale (columns)")
    print("| share | " + " | ".join(_name(a, b) for a, b in zip(NOISE_BANDS[:-1], NOISE_BANDS[1:])) + " |")
    print("| --- |" + " --- |" * (len(NOISE_BANDS) - 1))
    for lo, hi in zip(BANDS[:-1], BANDS[1:]):
        cells = []
        for a, b in zip(NOISE_BANDS[:-1], NOISE_BANDS[1:]):
            sel = [o for o in out if lo <= o[1] < hi and a <= o[3] < b and o[2] is not None]
            cells.append(f"{sum(o[2] > 5 for o in sel)} / {len(sel)}")
        print(f"| {_name(lo, hi)} | " + " | ".join(cells) + " |")
    slow = [o for o in out if o[2] is not None and o[2] > 8]
    for o in slow:
        print(f"run {o[0]}: share {o[1]:.2f}, latency {o[2]:g} ms, noise {o[3]:.2f}, survived {o[4]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
