"""When and at what spin the lost flights of a campaign leave the bound (issue 13).

    python tools/ft_loss_timeline.py --spec campaigns/judge/ft_law.toml --seed N DUMP.csv
        [--law default] [--workers 2] [--set NAME=VALUE ...] [--early 2.0]

DUMP.csv is a ``tools/ft_compare.py --dump`` file of that spec and seed. Each flight in it that
did not survive is flown again (in process, its campaign draw, the dump's law, the ``--set``
overrides), and the tool prints for it, from the rotor-loss switch on:

* when the 3-D deviation from the reference first passes 1, 2 and 3 m [s after the switch],
  and the yaw rate r then [rad/s, body z];
* the largest tilt in the first 2 s [deg] and when;
* the deviation at 1.25 s (the end of the spin-up window FT_SU_T) [m];
* the yaw rate at 1, 2 and 4 s.

Then the counts of the two kinds of loss: those that pass 1 m within ``--early`` s of the switch
(the spin-up) and those that pass it later (after the spin was up, usually as it slows under a yaw
torque). A flight flown again must end as the dump says (its max deviation to 1e-6 m); if not, the
dump was flown with other code or settings, and the tool says so and stops.
"""

import argparse
import math
import sys
from dataclasses import dataclass, replace
from multiprocessing import Pool
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from ft_compare import fly_draw  # noqa: E402
from ft_paired import DumpError, read_dump  # noqa: E402

from groundstation.harness.campaign.spec import CampaignError, draw, load_campaign  # noqa: E402
from groundstation.harness.scenario import inproc  # noqa: E402
from groundstation.harness.scenario.metrics import position_error  # noqa: E402

THRESHOLDS_M = (1.0, 2.0, 3.0)
TILT_WINDOW_S = 2.0
SPIN_UP_END_S = 1.25
R_AT_S = (1.0, 2.0, 4.0)
MATCH_M = 1e-6


@dataclass(frozen=True)
class Timeline:
    """One flight after the switch (module doc). ``passes``: per threshold of THRESHOLDS_M,
    (time [s], yaw rate [rad/s]) or None if never passed; ``tilt_max`` [deg] at ``tilt_max_t``
    [s]; ``dev_spin_up_end`` [m]; ``r_at``: the yaw rate at R_AT_S [rad/s] (None past the end)."""
    passes: tuple
    tilt_max: float
    tilt_max_t: float
    dev_spin_up_end: float | None
    r_at: tuple


def timeline(t, dev, r, tilt_deg) -> Timeline:
    """The Timeline of one flight from its samples after the switch: t [s, 0 at the switch,
    increasing], dev the 3-D deviation [m], r the yaw rate [rad/s], tilt_deg [deg]; 1-D arrays of
    one length, at least one sample."""
    t, dev, r, tilt_deg = (np.asarray(v, dtype=float) for v in (t, dev, r, tilt_deg))
    if not (t.ndim == 1 and t.size and t.shape == dev.shape == r.shape == tilt_deg.shape):
        raise ValueError("t, dev, r and tilt_deg must be 1-D arrays of one length, not empty")
    passes = []
    for th in THRESHOLDS_M:
        k = np.flatnonzero(dev > th)
        passes.append((float(t[k[0]]), float(r[k[0]])) if k.size else None)
    w = t < TILT_WINDOW_S
    kt = int(np.argmax(np.where(w, tilt_deg, -np.inf)))

    def at(x, ts):
        k = int(np.searchsorted(t, ts))
        return None if k >= t.size else float(x[k])
    r_at = tuple(at(r, ts) for ts in R_AT_S)
    return Timeline(passes=tuple(passes), tilt_max=float(tilt_deg[kt]), tilt_max_t=float(t[kt]),
                    dev_spin_up_end=at(dev, SPIN_UP_END_S), r_at=r_at)


def kind(tl: Timeline, early_s: float) -> str:
    """'spin-up' if the flight passes the first threshold within early_s of the switch, 'later'
    if after, 'never' if not at all (lost otherwise: a crash, or a detection judged wrong)."""
    p = tl.passes[0]
    if p is None:
        return "never"
    return "spin-up" if p[0] <= early_s else "later"


def fly_again(job):
    """(index, max deviation [m] as judged now, Timeline or None without a switch)."""
    spec, index, law, params = job
    _, res, j = fly_draw(spec, draw(spec, index), law, params)
    sw = j["fdd_switch_s"]
    if sw is None:
        return index, j["max_dev_m"], None
    log, col = res.log, inproc.COL
    m = log[:, col["t"]] >= sw
    dev = position_error(log[m], col)
    tilt = np.degrees(np.arccos(np.clip(np.cos(log[m, col["true_phi"]]) * np.cos(log[m, col["true_theta"]]),
                                        -1.0, 1.0)))
    return index, j["max_dev_m"], timeline(log[m, col["t"]] - sw, dev, log[m, col["true_r"]], tilt)


def _f(v, fmt):
    return "-" if v is None else format(v, fmt)


def row_line(row: dict, tl: Timeline | None, early_s: float) -> str:
    head = (f"run {row['index']:>4} e {row['model_error']:g} rotor {row['rotor']}"
            f" max dev {row['max_dev']:.2f} m")
    if tl is None:
        return head + "  no switch"
    ps = "  ".join(f">{th:g} m " + ("-" if p is None else f"{p[0]:.2f} s r {p[1]:+.2f}")
                   for th, p in zip(THRESHOLDS_M, tl.passes))
    return (f"{head}  {kind(tl, early_s):7s}  {ps}  tilt max {tl.tilt_max:.0f} deg at {tl.tilt_max_t:.2f} s"
            f"  dev at {SPIN_UP_END_S:g} s {_f(tl.dev_spin_up_end, '.2f')} m  r at "
            + " / ".join(_f(v, "+.2f") for v in tl.r_at) + f" ({'/'.join(f'{s:g}' for s in R_AT_S)} s)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dump", metavar="CSV", help="a tools/ft_compare.py --dump file of --spec and --seed")
    ap.add_argument("--spec", default=str(ROOT / "campaigns" / "judge" / "ft_law.toml"))
    ap.add_argument("--seed", type=int, required=True, help="the campaign seed the dump was flown on")
    ap.add_argument("--law", default="default", help="the law's name in the dump (ft_compare --laws)")
    ap.add_argument("--workers", type=int, default=2, help="processes (1: in this one)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="the overrides the dump was flown with")
    ap.add_argument("--early", type=float, default=2.0, metavar="S",
                    help="a loss passing 1 m within this long of the switch is a spin-up loss")
    a = ap.parse_args(argv)
    try:
        params = [(k, float(v)) for k, v in (s.split("=", 1) for s in a.set)]
    except ValueError:
        ap.error("--set takes NAME=VALUE with a number")
    try:
        rows = read_dump(a.dump, a.law)
    except DumpError as e:
        print(f"ft_loss_timeline: {e}", file=sys.stderr)
        return 2
    try:
        spec = replace(load_campaign(a.spec), seed=a.seed, fail_fraction=1.0,
                       runs=max(int(r["index"]) for r in rows.values()) + 1)
    except CampaignError as e:
        print(f"ft_loss_timeline: {e}", file=sys.stderr)
        return 2
    lost = [rows[i] for i in sorted(rows) if rows[i]["survived"] == "False"]
    jobs = [(spec, int(r["index"]), a.law, params) for r in lost]
    if a.workers > 1:
        with Pool(a.workers) as pool:
            out = pool.map(fly_again, jobs, chunksize=1)
    else:
        out = [fly_again(j) for j in jobs]
    print(f"{a.dump}: {len(lost)} of {len(rows)} flights lost; spec {a.spec} seed {a.seed} set {params}")
    counts = {"spin-up": 0, "later": 0, "never": 0, "no switch": 0}
    for row, (index, max_dev, tl) in zip(lost, out):
        now = max_dev if max_dev is not None else math.inf
        if not (abs(now - row["max_dev"]) <= MATCH_M or now == row["max_dev"]):
            print(f"ft_loss_timeline: run {index} flies to a max deviation of {now:.6f} m now, the dump says"
                  f" {row['max_dev']:.6f} m: the dump was flown with other code or settings", file=sys.stderr)
            return 3
        counts["no switch" if tl is None else kind(tl, a.early)] += 1
        print(row_line(row, tl, a.early))
    print(f"passing 1 m within {a.early:g} s of the switch: {counts['spin-up']}; later: {counts['later']};"
          f" never: {counts['never']}; no switch: {counts['no switch']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
