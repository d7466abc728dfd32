"""The claims judged over seeds (no flight): paired differences with a t interval, the
verdicts HELD / NOT HELD / INCONCLUSIVE / NO VERDICT, crashes scored as the worst flight,
claim (1) as a rate with its Wilson interval."""
from __future__ import annotations

import math

import pytest

from groundstation.harness.reproduce.definitions import CONTROLLER_ORDER, SUDDEN, WIND
from groundstation.harness.reproduce.paired import compare, paired_claims, t_interval, wilson

from test_reproduce_claims import _metrics, _sweep


def _seeds(n, changes=lambda seed: {}):
    """{seed: {scenario: {controller: metrics}}}, the better controllers better by a per-seed
    amount that varies (so the intervals have a width)."""
    out = {}
    for s in range(n):
        wiggle = 0.01 * ((s * 7) % 5)
        runs = {}
        for name in (SUDDEN, WIND):
            runs[name] = {}
            for cn in CONTROLLER_ORDER:
                kw = dict(pos_rmse_m=dict(ntsmc=0.30 + wiggle, **{"ntsmc-smd": 0.20, "ntsmc-nde": 0.10})[cn])
                kw.update(changes(s).get((name, cn), {}))
                runs[name][cn] = _metrics(name, cn, **kw)
        out[100 + s] = runs
    return out


def _v(claims):
    return {c["id"]: c["verdict"] for c in claims}


def test_intervals_against_scipy_and_by_hand():
    from scipy import stats
    vals = [0.3, 0.1, 0.4, 0.2, 0.25]
    mean, lo, hi = t_interval(vals)
    ref = stats.t.interval(0.95, len(vals) - 1, loc=sum(vals) / 5, scale=stats.sem(vals))
    assert (lo, hi) == pytest.approx(ref) and mean == pytest.approx(0.25)
    assert t_interval([1.0]) is None
    lo, hi = wilson(9, 10)
    assert (lo, hi) == pytest.approx((0.5958, 0.9821), abs=1e-4)
    assert wilson(0, 0) is None


def test_every_claim_held_when_every_seed_agrees():
    claims = paired_claims(_seeds(10), {100 + s: _sweep() for s in range(10)})
    assert [c["id"] for c in claims] == [1, 2, 3, 4, 5, 6]
    assert set(_v(claims).values()) == {"HELD"}
    c2 = claims[1]["comparisons"][0]
    assert c2["n"] == 10 and c2["wins"] == 10 and c2["ci95"][0] > 0
    assert [p["seed"] for p in c2["per_seed"]] == list(range(100, 110))
    assert c2["per_seed"][0]["diff"] == pytest.approx(0.30 - 0.20)
    for c in claims:
        assert c["line"].startswith(f"- **({c['id']}) HELD**")


def test_a_contradiction_is_not_held_and_a_split_is_inconclusive():
    worse = _seeds(10, lambda s: {(SUDDEN, "ntsmc-nde"): dict(pos_rmse_m=0.6)})
    assert _v(paired_claims(worse))[2] == "NOT HELD"
    split = _seeds(10, lambda s: {(SUDDEN, "ntsmc-nde"): dict(pos_rmse_m=0.6 if s % 2 else 0.0)})
    c = paired_claims(split)[1]
    assert c["verdict"] == "INCONCLUSIVE" and c["comparisons"][1]["says"] == "inconclusive"
    assert c["comparisons"][0]["says"] == "supports"


def test_one_seed_gives_no_verdict():
    claims = paired_claims(_seeds(1), {100: _sweep()})
    assert set(_v(claims).values()) == {"NO VERDICT"}


def test_a_crash_counts_as_the_worst_flight():
    # ntsmc crashes on every seed: its RMSE is replaced by the worst clean one (the nde's 0.9)
    crash = _seeds(6, lambda s: {(SUDDEN, "ntsmc"): dict(crashed=True, crash_time_s=2.0, pos_rmse_m=0.01),
                                 (SUDDEN, "ntsmc-nde"): dict(pos_rmse_m=0.9 if s == 0 else 0.1)})
    comp = paired_claims(crash)[1]["comparisons"][1]
    assert comp["per_seed"][1]["worse"] == pytest.approx(0.9)     # the crashed ntsmc, scored 0.9
    assert comp["per_seed"][0]["diff"] == pytest.approx(0.0)
    assert len(comp["crashes"]) == 6 and "seed 100 ntsmc" in comp["crashes"]
    pairs = [(1, dict(controller="a", crashed=True), dict(controller="b", crashed=True))]
    assert compare("x", pairs, "k")["says"] == "no data"


def test_claim_1_is_a_rate_with_its_interval():
    ok = paired_claims(_seeds(20))[0]
    assert ok["verdict"] == "HELD" and ok["n"] == 120 and ok["rate"] == 1.0
    late = paired_claims(_seeds(20, lambda s: {(SUDDEN, cn): dict(fdd_latency_ms=14.0) for cn in CONTROLLER_ORDER}))
    assert late[0]["verdict"] == "NOT HELD" and late[0]["rate"] == pytest.approx(0.5)
    few = paired_claims(_seeds(3))[0]
    assert few["verdict"] == "INCONCLUSIVE" and few["ci95"][0] < 0.9 < few["ci95"][1]
    assert not math.isnan(few["rate"])
