"""The campaign's numbers, from its rows alone (pure): ``summary.json`` and the breakdowns.

Counts (over the rows of the campaign, i.e. flights; a spec with two controllers has two
rows per draw):

    runs, failure_runs, fault_free_runs
    survived, survival_rate, survival_ci95   over the failure runs; the interval is Wilson's
                                             score interval at 95 % (:func:`wilson`)
    crashed                                  every crashed flight, with or without a failure
    false_alarms                             fault-free runs that switched, plus failure runs
                                             that switched before the failure
    wrong_rotor                              failure runs that switched after it to another rotor
    missed                                   failure runs that never switched
    fault_free_ok                            fault-free runs that flew on unharmed
    fdd_latency_ms {p50, p95, max}           over the failure runs the FDD named correctly
    fdd_reverts                              switches the FDD reverted (not confirmed)
    fdd_margin                               the 99.99th percentile of the FDD's decision
                                             statistic over its threshold, pooled over every
                                             judged tick of the fault-free spans (fault-free
                                             runs, failure runs before the failure): at most
                                             0.5 is the design goal (docs/fdd.md); from the
                                             rows' histograms, the upper edge of the bin it
                                             falls in (HIST_LO when below it)
    fdd_stat_max                             the largest value on those ticks
    max_dev_m {p50, p90, max}                over the failure runs (after the failure)

Percentiles are numpy's (linear interpolation); empty sets give None.  Wilson's interval
is written out here (five lines, checked against scipy's ``binomtest`` in the tests) so the
summary needs nothing beyond numpy.
"""
from __future__ import annotations

import math

import numpy as np

Z95 = 1.959963984540054          # two-sided 95 % normal quantile
FACTOR_BINS = 4                  # equal-width bins for a factor drawn from a range
HIST_LO = 0.1                    # the rows' histograms of the FDD statistic start here
HIST_BIN = 0.01                  # and have bins this wide (statistic over its threshold)
MARGIN_Q = 99.99                 # percentile of fdd_margin
FACTORS = ("rotor", "model_error", "speed", "wind", "start", "torque", "noise_scale", "fail_at",
           "effectiveness")


def wilson(k: int, n: int, z: float = Z95) -> list[float] | None:
    """Wilson score interval [lo, hi] of a proportion k/n (None when n = 0)."""
    if n <= 0:
        return None
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # at k = 0 and k = n the bound is exactly 0 or 1 (rounding would leave it just inside)
    return [0.0 if k == 0 else max(0.0, centre - half), 1.0 if k == n else min(1.0, centre + half)]


def percentiles(values, qs: dict[str, float]) -> dict:
    """{name: q-th percentile} of the non-None values, plus their max (None when empty)."""
    v = np.array([x for x in values if x is not None], dtype=float)
    out = {name: (float(np.percentile(v, q)) if len(v) else None) for name, q in qs.items()}
    out["max"] = float(v.max()) if len(v) else None
    return out


def stat_percentile(rows: list[dict], q: float = MARGIN_Q) -> float | None:
    """The q-th percentile of the FDD statistic over the ticks of the rows' histograms
    (fdd_ticks, fdd_stat_hist): the upper edge of the bin holding it, HIST_LO if it lies
    below the histograms, None without ticks."""
    n = sum(r.get("fdd_ticks") or 0 for r in rows)
    if n == 0:
        return None
    pooled: dict[int, int] = {}
    for r in rows:
        for b, c in r.get("fdd_stat_hist") or []:
            pooled[b] = pooled.get(b, 0) + c
    above = (1.0 - q / 100.0) * n           # ticks allowed above the percentile
    seen = 0
    for b in sorted(pooled, reverse=True):
        seen += pooled[b]
        if seen > above:
            return round((b + 1) * HIST_BIN, 6)
    return HIST_LO


def counts(rows: list[dict]) -> dict:
    """The counts and distributions of the module doc, over ``rows``."""
    fail = [r for r in rows if r["failure"]]
    free = [r for r in rows if not r["failure"]]
    survived = sum(r["survived"] for r in fail)
    return {
        "runs": len(rows), "failure_runs": len(fail), "fault_free_runs": len(free),
        "survived": survived,
        "survival_rate": survived / len(fail) if fail else None,
        "survival_ci95": wilson(survived, len(fail)),
        "crashed": sum(r["crashed"] for r in rows),
        "false_alarms": sum(r["early_switch"] for r in rows),
        "wrong_rotor": sum(r["wrong_rotor"] for r in fail),
        "missed": sum(r["fdd_switch_s"] is None for r in fail),
        "fault_free_ok": sum(r["survived"] for r in free),
        "fdd_latency_ms": percentiles([r["fdd_latency_ms"] for r in fail], {"p50": 50, "p95": 95}),
        "fdd_reverts": sum(r.get("fdd_reverts") or 0 for r in rows),
        "fdd_margin": stat_percentile(rows),
        "fdd_stat_max": max((r["fdd_stat_max"] for r in rows if r.get("fdd_stat_max") is not None),
                            default=None),
        "max_dev_m": percentiles([r["max_dev_m"] for r in fail], {"p50": 50, "p90": 90}),
    }


def summarize(spec, rows: list[dict], *, wall_time_s: float, flown: int, workers: int,
              startup_s: float = 0.0, flying_s: float = 0.0) -> dict:
    """``summary.json``: the counts over all rows (and per controller when there are several),
    plus this session's wall time (all of it; ``startup_s``: to the first task, the cluster's
    start and warm-up included; ``flying_s``: from there to the last result), flights flown
    per second (over the whole wall time) and worker threads."""
    doc = {"name": spec.name, "seed": spec.seed, "controllers": list(spec.controllers)}
    doc.update(counts(rows))
    if len(spec.controllers) > 1:
        doc["by_controller"] = {c: counts([r for r in rows if r["controller"] == c])
                                for c in spec.controllers}
    doc["wall_time_s"] = round(wall_time_s, 3)
    doc["startup_s"] = round(startup_s, 3)
    doc["flying_s"] = round(flying_s, 3)
    doc["flights_this_session"] = flown
    doc["flights_per_s"] = round(flown / wall_time_s, 3) if wall_time_s > 0 and flown else None
    doc["workers"] = workers
    return doc


WALL_CLOCK_KEYS = ("wall_time_s", "startup_s", "flying_s", "flights_this_session", "flights_per_s",
                   "workers")


def groups(spec, factor: str) -> list[tuple[str, object]]:
    """(label, test) for each group of a factor: one per value of a fixed value or a choice,
    FACTOR_BINS equal bins of a range (the last bin closed)."""
    d = spec.sample[factor]
    if d.kind != "uniform":
        return [(f"{v:g}" if isinstance(v, float) else str(v), (lambda x, v=v: x == v))
                for v in dict.fromkeys(d.values)]
    lo, hi = d.values
    if hi == lo:
        return [(f"{lo:g}", lambda x: True)]
    edges = np.linspace(lo, hi, FACTOR_BINS + 1).tolist()
    out = []
    for i in range(FACTOR_BINS):
        a, b = edges[i], edges[i + 1]
        last = i == FACTOR_BINS - 1
        out.append((f"{a:.3g}-{b:.3g}", (lambda x, a=a, b=b, last=last: a <= x < b or (last and x == b))))
    return out


def by_factor(spec, rows: list[dict], factor: str) -> list[dict]:
    """Survival of the failure runs per group of ``factor``: label, n, survived, rate, ci95."""
    fail = [r for r in rows if r["failure"]]
    out = []
    for label, test in groups(spec, factor):
        sel = [r for r in fail if r[factor] is not None and test(r[factor])]
        k = sum(r["survived"] for r in sel)
        out.append({"label": label, "n": len(sel), "survived": k,
                    "rate": k / len(sel) if sel else None, "ci95": wilson(k, len(sel))})
    return out


def outcome(r: dict) -> str:
    """One word for a flight: survived / crashed / false alarm / wrong rotor / missed / deviated."""
    if r["survived"]:
        return "survived" if r["failure"] else "ok"
    if r["crashed"]:
        return "crashed"
    if r["early_switch"]:
        return "false alarm"
    if r["wrong_rotor"]:
        return "wrong rotor"
    if r["failure"] and r["fdd_switch_s"] is None:
        return "missed"
    return "deviated"


def worst(rows: list[dict], n: int = 20) -> list[dict]:
    """The n worst flights: not survived first, crashes before the rest, then by deviation."""
    def badness(r):
        dev = r["max_dev_m"] if r["max_dev_m"] is not None else math.inf
        return (r["survived"], not r["crashed"], not (r["early_switch"] or r["wrong_rotor"]), -dev,
                r["index"], r["controller"])
    return sorted(rows, key=badness)[:n]
