"""The campaign's numbers: Wilson's interval against scipy, the counts, groups and the worst runs."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
from scipy.stats import binomtest

from groundstation.harness.campaign.spec import load_campaign
from groundstation.harness.campaign.summary import (WALL_CLOCK_KEYS, by_factor, counts, groups, outcome,
                                                    percentiles, summarize, wilson, worst)

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("k, n", [(0, 1), (1, 1), (0, 10), (7, 10), (10, 10), (543, 786), (1, 3000)])
def test_wilson_matches_scipy(k, n):
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson(k, n) == pytest.approx([ci.low, ci.high], abs=1e-12)
    lo, hi = wilson(k, n)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


def test_wilson_of_nothing_is_none():
    assert wilson(0, 0) is None


def test_percentiles_skip_none_and_handle_empty():
    assert percentiles([None, 1.0, 3.0, None, 2.0], {"p50": 50}) == {"p50": 2.0, "max": 3.0}
    assert percentiles([None], {"p50": 50, "p95": 95}) == {"p50": None, "p95": None, "max": None}


def flight(i, *, failure=True, survived=True, crashed=False, early=False, wrong=False, switch=1.0,
           latency=6.0, dev=1.0, rotor=1, ctl="ntsmc-nde", **draws):
    r = {"index": i, "controller": ctl, "failure": failure, "survived": survived, "crashed": crashed,
         "early_switch": early, "wrong_rotor": wrong, "fdd_switch_s": switch, "fdd_latency_ms": latency,
         "max_dev_m": dev, "rotor": rotor if failure else None, "model_error": 0.0, "speed": 0.5,
         "wind": 0.1, "start": "air", "torque": 0.0, "noise_scale": 1.0, "fail_at": 5.0,
         "effectiveness": 0.0 if failure else None}
    r.update(draws)
    return r


ROWS = [
    flight(0, latency=4.0, dev=0.5),
    flight(1, survived=False, crashed=True, latency=8.0, dev=7.0, rotor=2),
    flight(2, survived=False, early=True, switch=0.5, latency=None, dev=2.0, rotor=3),
    flight(3, survived=False, wrong=True, latency=None, dev=2.5, rotor=4),
    flight(4, survived=False, switch=None, latency=None, dev=1.5, rotor=4, model_error=0.7),
    flight(5, failure=False, switch=None, latency=None, dev=0.1),
    flight(6, failure=False, survived=False, early=True, switch=3.0, latency=None, dev=0.2),
    flight(7, survived=False, latency=6.0, dev=3.5, speed=1.9, start="ground"),
]


def test_counts_follow_the_definitions():
    c = counts(ROWS)
    assert (c["runs"], c["failure_runs"], c["fault_free_runs"]) == (8, 6, 2)
    assert c["survived"] == 1 and c["survival_rate"] == pytest.approx(1 / 6)
    assert c["survival_ci95"] == wilson(1, 6)
    assert (c["crashed"], c["false_alarms"], c["wrong_rotor"]) == (1, 2, 1)
    assert (c["missed"], c["fault_free_ok"]) == (1, 1)
    assert c["fdd_latency_ms"] == {"p50": 6.0, "p95": pytest.approx(7.8), "max": 8.0}
    assert c["max_dev_m"]["max"] == 7.0 and c["max_dev_m"]["p50"] == pytest.approx(2.25)


def test_summary_per_controller_and_wall_clock_keys():
    spec = load_campaign(ROOT / "campaigns" / "envelope.toml")
    two = replace(spec, controllers=("ntsmc", "ntsmc-nde"))
    rows = ROWS + [dict(r, controller="ntsmc", survived=True) for r in ROWS]
    s = summarize(two, rows, wall_time_s=2.0, flown=16, workers=2)
    assert s["runs"] == 16 and s["by_controller"]["ntsmc"]["survived"] == 6
    assert s["by_controller"]["ntsmc-nde"] == counts(ROWS)
    assert s["flights_per_s"] == 8.0 and set(WALL_CLOCK_KEYS) <= set(s)
    assert "by_controller" not in summarize(spec, ROWS, wall_time_s=1.0, flown=0, workers=0)


def test_groups_and_survival_by_factor():
    spec = load_campaign(ROOT / "campaigns" / "envelope.toml")
    assert [g for g, _ in groups(spec, "rotor")] == ["1", "2", "3", "4"]
    labels = [g for g, _ in groups(spec, "speed")]
    assert labels == ["0-0.5", "0.5-1", "1-1.5", "1.5-2"]
    tests = [t for _, t in groups(spec, "speed")]
    assert [sum(t(x) for t in tests) for x in (0.0, 0.5, 1.99, 2.0)] == [1, 1, 1, 1]
    by_rotor = {g["label"]: g for g in by_factor(spec, ROWS, "rotor")}
    assert by_rotor["1"]["n"] == 2 and by_rotor["1"]["survived"] == 1     # fault-free runs left out
    assert by_rotor["4"]["n"] == 2 and by_rotor["4"]["rate"] == 0.0
    assert by_rotor["4"]["ci95"] == wilson(0, 2)


def test_outcomes_and_worst_order():
    assert [outcome(r) for r in ROWS] == ["survived", "crashed", "false alarm", "wrong rotor", "missed", "ok",
                                          "false alarm", "deviated"]
    order = [r["index"] for r in worst(ROWS, 6)]
    assert order[0] == 1                                 # the crash first
    assert set(order[1:4]) == {2, 3, 6} and order[1] == 3   # then the switching errors by deviation
    assert order[4:] == [7, 4]


def test_fdd_margin_is_the_pooled_percentile_of_the_rows_histograms():
    """stat_percentile pools the rows' histograms (bins of HIST_BIN from HIST_LO) over all
    their judged ticks and gives the upper edge of the bin holding the percentile."""
    from groundstation.harness.campaign.summary import HIST_BIN, HIST_LO, stat_percentile
    b_lo, b_hi = int(round(0.2 / HIST_BIN)), int(round(0.45 / HIST_BIN))
    rows = [{"fdd_ticks": 60000, "fdd_stat_hist": [[b_lo, 100]]},
            {"fdd_ticks": 40000, "fdd_stat_hist": [[b_lo, 50], [b_hi, 11]]},
            {"fdd_ticks": None, "fdd_stat_hist": None}]
    # 100,000 ticks: 0.01 % = 10 ticks may lie above; 11 lie in the bin of 0.45
    assert stat_percentile(rows, 99.99) == pytest.approx((b_hi + 1) * HIST_BIN)
    # 0.1 % = 100 ticks may lie above: the 11 and 90 of the 150 at 0.2 -> the bin of 0.2
    assert stat_percentile(rows, 99.9) == pytest.approx((b_lo + 1) * HIST_BIN)
    assert stat_percentile(rows, 50.0) == HIST_LO                 # below the histograms
    assert stat_percentile([{"fdd_ticks": 0, "fdd_stat_hist": []}]) is None
