"""The fault-tolerant laws side by side on the same campaign draws (issue 13).

    python tools/ft_compare.py [--spec campaigns/envelope.toml] --seed N --runs N
        [--laws default,linear,paper] [--model-error 0.7] [--workers 2] [--set NAME=VALUE ...]
        [--share N] [--worst N] [--by rotor,torque,phase] [--dump CSV] [--cases nominal|issue]

Flies the failure runs 0..N-1 of the campaign (its draws with ``fail_fraction = 1``; the
spec's own controller) once per law, in process, and prints per law:

* the campaign's judgement (groundstation/harness/campaign/flights.py judge): survival with
  Wilson's 95 % interval, crashes, false alarms (switch before the failure), wrong rotor;
* over the flights whose detection was correct (the right rotor, after the failure), what the
  law controls: crashes, fly-aways (not crashed, max deviation > 10 m), deviation > 3 m, max
  deviation p50/p90/max after the failure (a crash without one counts as 1,000 m), RMSE 5-20 s
  mean and max;
* chattering: the body-rate (p, q) high-frequency RMS from 1 s after the switch to the end,
  the rates minus their 50 ms centred moving average (what is left above ~10 Hz) [rad/s];
* with ``--share N``: on the first N correct-detection flights, flown step by step, the
  terminal terms' share of the pair torque command after the switch, RMS(tau_terminal) /
  RMS(tau_cmd) (the NTSMC's telemetry ``ft_nt``; zero for the other laws).

``--by rotor,torque`` adds, per law, the correct detections split by those draw fields (survived,
crashed, deviation > 3 m per group), to compare rotors and the extra torque; ``phase`` is the
quarter of the extra torque's period at the failure (torque_phase_quarter).  ``--dump CSV``
writes every flight's draw fields and outcome.

``--cases nominal`` flies instead the nominal vehicle (e = 0, seed 10, default noise), each
rotor lost at 5 s, hover and a 2 m/s leg (26 s flights); ``--cases issue`` the issue-13
cases on scenarios/paper_sudden_failure.toml: rotor 4 at 13.7 s seed 7, rotor 1 at 9.3 s seed
11, and the file's rotor 2 at 8 s on seeds 24 and 29.  Each prints one line per flight.

``--set NAME=VALUE`` overrides autopilot parameters for every law (tuning).  Use tuning
seeds (docs/evaluation.md), not the judging one.
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
from dataclasses import replace
from multiprocessing import Pool
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from groundstation.harness.campaign.flights import judge  # noqa: E402
from groundstation.harness.campaign.spec import draw, load_campaign, run_scenario  # noqa: E402
from groundstation.harness.campaign.summary import wilson  # noqa: E402
from groundstation.harness.scenario import inproc  # noqa: E402

FLYAWAY_M = 10.0
HF_WINDOW_S = 0.05


def chattering(log, switch_s) -> float | None:
    """Body-rate high-frequency RMS [rad/s] from 1 s after the switch (module doc)."""
    if switch_s is None:
        return None
    t = log[:, inproc.COL["t"]]
    pq = log[:, [inproc.COL["true_p"], inproc.COL["true_q"]]]
    n = max(3, int(round(HF_WINDOW_S * inproc.CONTROL_RATE_HZ)) | 1)
    kern = np.ones(n) / n
    hf = np.stack([pq[:, k] - np.convolve(pq[:, k], kern, mode="same") for k in range(2)], axis=1)
    keep = (t >= switch_s + 1.0) & (np.arange(len(t)) >= n) & (np.arange(len(t)) < len(t) - n)
    if not keep.any():
        return None
    return float(np.sqrt(np.mean(np.sum(hf[keep] ** 2, axis=1))))


def _recording_autopilot(store):
    """An Autopilot class that keeps (t_since_switch, tau_terminal, tau_cmd) of each tick."""
    from autopilot.core.layout import OFFSETS

    base = inproc.Autopilot
    t_nt = OFFSETS["T_FT_NT"]

    class Recording(base):
        def step(self, meas):
            out = super().step(meas)
            tel = self.core.tel
            store.append((tel[t_nt + 2], tel[t_nt + 3]))
            return out
    return Recording


def terminal_share(sc, switch_s) -> float | None:
    """RMS of the terminal terms' torque over RMS of the pair torque command, after the switch."""
    store: list = []
    saved = inproc.Autopilot
    inproc.Autopilot = _recording_autopilot(store)
    try:
        inproc.run_inproc(sc, step_by_step=True)
    finally:
        inproc.Autopilot = saved
    a = np.array(store)
    k0 = int(math.ceil(switch_s * inproc.CONTROL_RATE_HZ))
    a = a[k0 + 1:]
    if len(a) == 0 or not np.any(a[:, 1]):
        return 0.0
    return float(np.sqrt(np.mean(a[:, 0] ** 2)) / np.sqrt(np.mean(a[:, 1] ** 2)))


def torque_phase_quarter(fail_at: float) -> int:
    """The quarter (0-3) of the period of the paper's extra torque (sin t on roll and yaw, cos t on
    pitch, from t = 0) at the failure time fail_at [s]: 0 and 1 roll / yaw part positive, 2 and 3
    negative; 0 and 3 the pitch part positive."""
    return int(4.0 * (fail_at % (2.0 * math.pi)) / (2.0 * math.pi)) % 4


def fly_draw(spec, d, law, params):
    """(scenario, in-process result, campaign judgement) of the campaign draw d flown with the
    FT law ``law`` and the autopilot overrides ``params`` ((NAME, value) pairs)."""
    sc = run_scenario(spec, d, spec.controllers[0])
    sc = replace(sc, ft_law=law, params=sc.params + tuple(params))
    res = inproc.run_inproc(sc)
    return sc, res, judge(spec, d, res.report, res.log)


def fly(job):
    spec, d, law, params = job
    sc, res, j = fly_draw(spec, d, law, params)
    correct = (j["fdd_switch_s"] is not None and not j["early_switch"]
               and res.report["fdd_motor"] == d["rotor"])
    return {"index": d["index"], "law": law, "model_error": d["model_error"], "rotor": d["rotor"],
            "speed": d["speed"], "torque": d["torque"], "start": d["start"], "wind": d["wind"],
            "fail_at": d["fail_at"], "phase": torque_phase_quarter(d["fail_at"]),
            "crashed": res.report["crashed"], "survived": j["survived"],
            "early": j["early_switch"], "wrong": j["wrong_rotor"], "correct": correct,
            "max_dev": j["max_dev_m"], "rmse": res.report["pos_rmse_5_20_m"],
            "chat": chattering(res.log, j["fdd_switch_s"]), "switch": j["fdd_switch_s"], "sc": sc}


def case_scenarios(which):
    """(label, scenario) of the fixed cases of ``--cases`` (module doc)."""
    from groundstation.harness.scenario.spec import load_scenario, parse_scenario
    if which == "issue":
        sudden = load_scenario(ROOT / "scenarios" / "paper_sudden_failure.toml")
        return [("seed 7 rotor 4 @13.7", sudden.with_overrides(seed=7, fail_motor=4, fail_at=13.7)),
                ("seed 11 rotor 1 @9.3", sudden.with_overrides(seed=11, fail_motor=1, fail_at=9.3)),
                ("seed 24 rotor 2 @8", sudden.with_overrides(seed=24)),
                ("seed 29 rotor 2 @8", sudden.with_overrides(seed=29))]
    out = []
    for cruise in (False, True):
        for rotor in (1, 2, 3, 4):
            data = {"name": "nominal", "duration": 26.0, "seed": 10, "controller": "ntsmc-nde",
                    "model_error": 0.0, "initial": {"position": [0.0, 0.0, 2.5], "airborne": True},
                    "events": [{"t": 5.0, "kind": "fail", "rotor": rotor}]}
            if cruise:
                data.update(waypoints=[{"position": [60.0, 0.0, 2.5], "speed": 2.0}], mission_start=0.5)
            out.append((f"{'cruise 2 m/s' if cruise else 'hover'} rotor {rotor}", parse_scenario(data)))
    return out


def fly_case(job):
    label, sc, law, params = job
    sc = replace(sc, ft_law=law, params=sc.params + tuple(params))
    res = inproc.run_inproc(sc)
    r = res.report
    t = res.column("t")
    lost = np.flatnonzero(res.column("lost") != 0)
    return (label, law, r["crashed"], r["fdd_motor"], r["false_alarms"], r["max_pos_err_after_fail_m"],
            r["pos_rmse_5_20_m"], chattering(res.log, float(t[lost[0]]) if len(lost) else None))


def _pct(v, q):
    v = [x for x in v if x is not None]
    return float(np.percentile(v, q)) if v else float("nan")


def summary_lines(rows, law) -> list[str]:
    r = [x for x in rows if x["law"] == law]
    n = len(r)
    k = sum(x["survived"] for x in r)
    lo, hi = wilson(k, n) or (float("nan"), float("nan"))
    c = [x for x in r if x["correct"]]
    dev = [x["max_dev"] if x["max_dev"] is not None else 1e3 for x in c]
    rm = [x["rmse"] for x in c if x["rmse"] is not None]
    ch = [x["chat"] for x in c if x["chat"] is not None]
    return [
        f"{law:8s} survival {k}/{n} = {100 * k / max(n, 1):.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"
        f"  crashed {sum(x['crashed'] for x in r)}  early {sum(x['early'] for x in r)}"
        f"  wrong {sum(x['wrong'] for x in r)}",
        f"{'':8s} correct detections {len(c)}: crashed {sum(x['crashed'] for x in c)}"
        f"  fly-away {sum(d > FLYAWAY_M and not x['crashed'] for d, x in zip(dev, c))}"
        f"  dev>3m {sum(d > 3.0 for d in dev)}"
        f"  dev p50 {_pct(dev, 50):.2f} p90 {_pct(dev, 90):.2f} max {max(dev, default=float('nan')):.2f} m"
        f"  RMSE5-20 mean {np.mean(rm) if rm else float('nan'):.3f} max {max(rm, default=float('nan')):.3f} m"
        f"  chatter {np.mean(ch) if ch else float('nan'):.4f} rad/s",
    ]


def split_lines(rows, law, fields) -> list[str]:
    """Correct detections of one law per group of the draw fields (``--by``): n, survived,
    crashed, deviation > 3 m (a crash counts as above)."""
    c = [x for x in rows if x["law"] == law and x["correct"]]
    groups: dict = {}
    for x in c:
        groups.setdefault(tuple(x[f] for f in fields), []).append(x)
    out = []
    for key in sorted(groups):
        g = groups[key]
        big = sum(x["crashed"] or x["max_dev"] is None or x["max_dev"] > 3.0 for x in g)
        out.append(f"{'':8s}  {' '.join(f'{f} {v}' for f, v in zip(fields, key))}: n {len(g)}"
                   f"  survived {sum(x['survived'] for x in g)}  crashed {sum(x['crashed'] for x in g)}"
                   f"  dev>3m {big}")
    return out


DUMP_FIELDS = ("index", "law", "model_error", "rotor", "speed", "torque", "start", "wind", "fail_at",
               "phase", "correct", "crashed", "survived", "max_dev", "rmse", "chat", "switch")


def dump_rows(rows, path) -> None:
    """One CSV line per flight and law (``--dump``): the draw fields and the outcome."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(DUMP_FIELDS)
        for x in rows:
            w.writerow([x[k] for k in DUMP_FIELDS])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default=str(ROOT / "campaigns" / "envelope.toml"))
    ap.add_argument("--seed", type=int, help="campaign seed (required without --cases)")
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--laws", default="default,linear,paper")
    ap.add_argument("--model-error", type=float, help="only the draws with this model error")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--share", type=int, default=0, metavar="N")
    ap.add_argument("--by", default="", metavar="FIELDS", help="split correct detections, e.g. rotor,torque")
    ap.add_argument("--cases", choices=["nominal", "issue"], help="fixed cases instead of draws")
    ap.add_argument("--worst", type=int, default=0, metavar="N", help="list the N worst flights per law")
    ap.add_argument("--dump", metavar="CSV", help="write one line per flight and law to this file")
    a = ap.parse_args(argv)
    params = [(k, float(v)) for k, v in (s.split("=", 1) for s in a.set)]
    laws = a.laws.split(",")
    if a.cases:
        jobs = [(lab, sc, law, params) for lab, sc in case_scenarios(a.cases) for law in laws]
        with Pool(a.workers) as pool:
            out = pool.map(fly_case, jobs, chunksize=1)
        print(f"cases {a.cases} set {params}")
        for law in laws:
            r = [x for x in out if x[1] == law]
            for x in r:
                print(f"{law:8s} {x[0]:22s} crashed {x[2]}  fdd {x[3]}  false alarms {x[4]}  max dev"
                      f" {x[5]:.3f} m  RMSE5-20 {x[6] if x[6] is None else round(x[6], 4)} m"
                      f"  chatter {x[7] if x[7] is None else round(x[7], 4)}")
            dev = [x[5] for x in r]; rm = [x[6] for x in r if x[6] is not None]
            print(f"{law:8s} worst max dev {max(dev):.3f} m"
                  f"  worst RMSE5-20 {max(rm, default=float('nan')):.4f} m")
        return 0
    if a.seed is None:
        ap.error("--seed is required without --cases")
    spec = replace(load_campaign(a.spec), seed=a.seed, fail_fraction=1.0, runs=a.runs)
    draws = [draw(spec, i) for i in range(a.runs)]
    if a.model_error is not None:
        draws = [d for d in draws if abs(d["model_error"] - a.model_error) < 1e-9]
    jobs = [(spec, d, law, params) for d in draws for law in laws]
    with Pool(a.workers) as pool:
        rows = pool.map(fly, jobs, chunksize=1)
    print(f"spec {a.spec} seed {a.seed} runs 0..{a.runs - 1} ({len(draws)} flights per law)"
          f" set {params}")
    if a.dump:
        dump_rows(rows, a.dump)
    for law in laws:
        for line in summary_lines(rows, law):
            print(line)
        if a.by:
            for line in split_lines(rows, law, a.by.split(",")):
                print(line)
        if a.share:
            c = [x for x in rows if x["law"] == law and x["correct"]][:a.share]
            sh = [terminal_share(x["sc"], x["switch"]) for x in c]
            print(f"{'':8s} terminal share of the torque command over {len(sh)} flights:"
                  f" mean {np.mean(sh):.3f} min {min(sh):.3f} max {max(sh):.3f}")
        if a.worst:
            r = sorted((x for x in rows if x["law"] == law),
                       key=lambda x: -(x["max_dev"] if x["max_dev"] is not None else 1e3))
            for x in r[:a.worst]:
                print(f"{'':8s}  run {x['index']:4d} e {x['model_error']} rotor {x['rotor']}"
                      f" v {x['speed']:.2f} torque {x['torque']} {x['start']} wind {x['wind']:.2f}"
                      f" dev {x['max_dev']} rmse {x['rmse']} crashed {x['crashed']}"
                      f" correct {x['correct']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
