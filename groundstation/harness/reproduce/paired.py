"""The claims of section 4 judged over many seeds: paired differences, 95 % intervals,
HELD / NOT HELD / INCONCLUSIVE (pure: metrics in, verdicts out).

Every seed is one model-error draw and one sensor-noise sequence, flown by every compared
controller (paired: the same draws). For a comparison "A has a smaller M than B" the
per-seed difference is d_s = M_B - M_A (positive supports the claim); its mean over the
seeds gets a Student-t 95 % interval. A crashed run's M is replaced by the largest M of the
comparison's runs that did not crash (a crash is at least as bad as the worst flight), and
the crash is named. A comparison *supports* the claim when its interval lies above 0,
*contradicts* it when it lies below 0, and is *inconclusive* when it holds 0.

A claim is HELD when every comparison it makes supports it, NOT HELD when one contradicts
it, INCONCLUSIVE otherwise; with fewer than MIN_SEEDS seeds it gets NO VERDICT.

Claim (1) is a rate, not a difference: the share of the failure flights (every seed,
controller and scenario) in which the FDD named M2 within FDD_CLAIM_MS with no false alarm,
with its Wilson 95 % interval: HELD when the interval lies above FDD_CLAIM_RATE, NOT HELD
when it lies below, INCONCLUSIVE otherwise.
"""
from __future__ import annotations

import math

from .definitions import CONTROLLER_ORDER, FDD_CLAIM_MS, SUDDEN, WIND

MIN_SEEDS = 2
FDD_CLAIM_RATE = 0.9      # claim (1): "switches within ~10 ms" read as in at least 90 % of flights
Z95 = 1.959963984540054

HELD, NOT_HELD, INCONCLUSIVE, NO_VERDICT = "HELD", "NOT HELD", "INCONCLUSIVE", "NO VERDICT"


def t_interval(values: list[float]) -> tuple[float, float, float] | None:
    """(mean, lo, hi) of the mean with a Student-t 95 % interval; None for fewer than 2 values."""
    n = len(values)
    if n < 2:
        return None
    from scipy.stats import t

    mean = sum(values) / n
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    half = float(t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
    return mean, mean - half, mean + half


def wilson(k: int, n: int) -> tuple[float, float] | None:
    """Wilson 95 % interval of the rate k / n; None for n = 0."""
    if n == 0:
        return None
    p = k / n
    den = 1.0 + Z95 ** 2 / n
    mid = (p + Z95 ** 2 / (2 * n)) / den
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95 ** 2 / (4 * n * n)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


def compare(label: str, pairs: list[tuple[int, dict, dict]], key: str) -> dict:
    """One paired comparison "better has a smaller ``key`` than worse" over the seeds.

    ``pairs``: (seed, better run metrics, worse run metrics). Returns the per-seed
    differences, the crashes, the interval and what it says (supports / contradicts /
    inconclusive / no data)."""
    clean = [r[key] for _, a, b in pairs for r in (a, b) if not r["crashed"] and r.get(key) is not None]
    worst = max(clean) if clean else None
    diffs, crashes, per_seed = [], [], []
    for seed, a, b in pairs:
        va, vb = (worst if r["crashed"] else r.get(key) for r in (a, b))
        for r in (a, b):
            if r["crashed"]:
                crashes.append(f"seed {seed} {r['controller']}")
        if va is None or vb is None:
            continue
        diffs.append(vb - va)
        per_seed.append(dict(seed=seed, better=va, worse=vb, diff=vb - va))
    ci = t_interval(diffs)
    if ci is None:
        says = "no data"
    elif ci[1] > 0:
        says = "supports"
    elif ci[2] < 0:
        says = "contradicts"
    else:
        says = "inconclusive"
    return dict(label=label, key=key, n=len(diffs), per_seed=per_seed, crashes=crashes,
                mean=ci[0] if ci else None, ci95=[ci[1], ci[2]] if ci else None, says=says,
                wins=sum(d > 0 for d in diffs))


def _verdict(comparisons: list[dict], n_seeds: int) -> str:
    if n_seeds < MIN_SEEDS:
        return NO_VERDICT
    says = [c["says"] for c in comparisons]
    if any(s == "contradicts" for s in says):
        return NOT_HELD
    if says and all(s == "supports" for s in says):
        return HELD
    return INCONCLUSIVE


def _pairs(per_seed: dict, scenario: str, better: str, worse: str) -> list[tuple[int, dict, dict]]:
    return [(s, runs[scenario][better], runs[scenario][worse]) for s, runs in sorted(per_seed.items())
            if scenario in runs]


def _fmt(c: dict, nd: int = 3) -> str:
    if c["ci95"] is None:
        return f"{c['label']}: no data"
    crash = f"; crashed: {', '.join(c['crashes'])}" if c["crashes"] else ""
    return (f"{c['label']}: mean difference {c['mean']:+.{nd}f} (95 % CI {c['ci95'][0]:+.{nd}f} to "
            f"{c['ci95'][1]:+.{nd}f}), claim side in {c['wins']} of {c['n']} seeds: {c['says']}{crash}")


def _rate_claim(per_seed: dict, n_seeds: int) -> dict:
    flights = [(s, name, runs[name][cn]) for s, runs in sorted(per_seed.items())
               for name in (SUDDEN, WIND) if name in runs for cn in CONTROLLER_ORDER]
    ok = [r["fdd_motor"] == r["failed_motor"] == 2 and r["fdd_latency_ms"] is not None
          and r["fdd_latency_ms"] <= FDD_CLAIM_MS and not r["false_alarms"] for _, _, r in flights]
    k, n = sum(ok), len(ok)
    ci = wilson(k, n)
    lat = sorted(r["fdd_latency_ms"] for _, _, r in flights if r["fdd_latency_ms"] is not None)
    if n_seeds < MIN_SEEDS or ci is None:
        verdict = NO_VERDICT
    elif ci[0] > FDD_CLAIM_RATE:
        verdict = HELD
    elif ci[1] < FDD_CLAIM_RATE:
        verdict = NOT_HELD
    else:
        verdict = INCONCLUSIVE
    misses = [f"seed {s} {name}/{r['controller']} (rotor {r['fdd_motor']}, "
              f"{r['fdd_latency_ms']} ms, false alarms {r['false_alarms']})"
              for (s, name, r), good in zip(flights, ok) if not good]
    detail = (f"{k} of {n} failure flights ({n_seeds} seeds x 3 controllers x 2 scenarios) switched to the "
              f"fault-tolerant law for M2 within {FDD_CLAIM_MS:g} ms with no false alarm"
              + (f" (95 % CI {100 * ci[0]:.1f}-{100 * ci[1]:.1f} %, against {100 * FDD_CLAIM_RATE:g} %)"
                 if ci else "")
              + (f"; latency median {lat[len(lat) // 2]:g} ms, max {lat[-1]:g} ms" if lat else "")
              + (f"; not: {'; '.join(misses[:6])}" + (" ..." if len(misses) > 6 else "") if misses else "")
              + ".")
    return dict(id=1, claim=f"The FDD switches from the fault-free to the fault-tolerant controller after M2 "
                            f"fails (within ~{FDD_CLAIM_MS:g} ms).",
                verdict=verdict, rate=k / n if n else None, ci95=list(ci) if ci else None, n=n, detail=detail)


def _sweep_increase(sweep: dict, own_key: str) -> float | None:
    rows = sweep["rows"]
    lo, hi = rows[0][own_key], rows[-1][own_key]
    return None if lo is None or hi is None else hi - lo


def paired_claims(per_seed: dict[int, dict], sweeps: dict[int, dict] | None = None) -> list[dict]:
    """The six claims over the seeds. ``per_seed``: {seed: {scenario: {controller: metrics}}}
    (the metrics of :func:`.metrics.analyse_run`); ``sweeps``: {seed: :func:`.metrics.sweep_rows`}."""
    n_seeds = len(per_seed)
    out = [_rate_claim(per_seed, n_seeds)]
    texts = {
        2: ("NTSMC-SMD and NTSMC-NDE have a smaller position error than pure NTSMC in the sudden-failure "
            "case.", SUDDEN, "pos_rmse_m", "position RMSE [m]"),
        4: ("Under the wind, NTSMC-SMD and NTSMC-NDE have a smaller position error inside the wind window "
            "than pure NTSMC.", WIND, "pos_rmse_wind_m", "position RMSE in the wind window [m]"),
    }
    for cid, (claim, scenario, key, what) in texts.items():
        comps = [compare(f"{what}, {cn} < ntsmc", _pairs(per_seed, scenario, cn, "ntsmc"), key)
                 for cn in ("ntsmc-smd", "ntsmc-nde")]
        out.append(dict(id=cid, claim=claim, verdict=_verdict(comps, n_seeds), comparisons=comps,
                        detail="; ".join(_fmt(c) for c in comps) + "."))
    comps3 = [compare(f"{name}: chattering [rad/s], ntsmc-nde < ntsmc-smd",
                      _pairs(per_seed, name, "ntsmc-nde", "ntsmc-smd"), "chatter_rate_rad_s")
              for name in (SUDDEN, WIND)]
    out.append(dict(id=3, claim="NTSMC-NDE chatters less in attitude than NTSMC-SMD (both scenarios).",
                    verdict=_verdict(comps3, n_seeds), comparisons=comps3,
                    detail="; ".join(_fmt(c, 4) for c in comps3) + "."))
    # (5): each estimator in its own loop, wind scenario: the NDE run against the SMD run
    comps5 = []
    for label, nde_key, smd_key in (("wind-force RMSE [N]", "f_rmse_nde_N", "f_rmse_smd_N"),
                                    ("inner-loop RMSE [rad/s^2]", "g_rmse_nde", "g_rmse_smd")):
        pairs = [(s, dict(w["ntsmc-nde"], est=w["ntsmc-nde"][nde_key]),
                  dict(w["ntsmc-smd"], est=w["ntsmc-smd"][smd_key]))
                 for s, runs in sorted(per_seed.items()) if WIND in runs for w in [runs[WIND]]]
        comps5.append(compare(f"{label}, NDE < SMD", pairs, "est"))
    out.append(dict(id=5, claim="The NDE estimate has a lower RMSE than the SMD estimate (Fig. 12).",
                    verdict=_verdict(comps5, n_seeds), comparisons=comps5,
                    detail="wind scenario, each estimator in its own loop: "
                           + "; ".join(_fmt(c, 4) for c in comps5) + "."))
    if sweeps:
        comps6 = []
        for label, nk, sk in (("wind-force RMSE increase [N]", "f_nde_own", "f_smd_own"),
                              ("inner-loop RMSE increase [rad/s^2]", "g_nde_own", "g_smd_own")):
            pairs = []
            for s, sw in sorted(sweeps.items()):
                ends = (sw["rows"][0], sw["rows"][-1])
                side = [dict(controller=cn, crashed=any(k in r["crashed_keys"] for r in ends),
                             inc=_sweep_increase(sw, k)) for cn, k in (("ntsmc-nde", nk), ("ntsmc-smd", sk))]
                pairs.append((s, side[0], side[1]))
            comps6.append(compare(f"{label}, NDE < SMD", pairs, "inc"))
        lv = next(iter(sweeps.values()))["levels"]
        out.append(dict(id=6, claim="The NDE is less sensitive to sensor noise than the SMD (noise sweep).",
                        verdict=_verdict(comps6, n_seeds), comparisons=comps6,
                        detail=f"increase of each estimator's RMSE in its own loop from {lv[0]:g}x to {lv[-1]:g}x "
                               "noise: " + "; ".join(_fmt(c, 4) for c in comps6) + "."))
    out.sort(key=lambda d: d["id"])
    for d in out:
        d["line"] = f"- **({d['id']}) {d['verdict']}**: {d['claim']} {d['detail']}"
    return out
