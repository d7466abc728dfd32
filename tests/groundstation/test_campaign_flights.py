"""A campaign row from a real flight (in process, no Dask): the report kept as is, the judgement
of switch time, deviation and survival."""
from __future__ import annotations

from dataclasses import replace

import pytest

from groundstation.harness.campaign.flights import (COLUMNS, DRAW_KEYS, REPORT_KEYS, WALL_KEYS, fly_run,
                                                    judge)
from groundstation.harness.campaign.spec import draw, parse_campaign, run_scenario
from groundstation.harness.scenario.inproc import COL, run_inproc

SPEC = parse_campaign({"name": "t", "runs": 40, "seed": 5, "fail_fraction": 0.5, "after_failure": 3.0,
                       "sample": {"fail_at": {"uniform": [1.5, 2.5]}, "speed": {"uniform": [0.0, 1.0]},
                                  "model_error": 0.3, "noise_scale": 1.0, "wind": 0.1,
                                  "turbulence": 0.02}})


def first(failure: bool) -> int:
    return next(i for i in range(SPEC.runs) if draw(SPEC, i)["failure"] == failure)


@pytest.fixture(scope="module")
def failure_flight():
    i = first(True)
    d = draw(SPEC, i)
    return d, run_inproc(run_scenario(SPEC, d, "ntsmc-nde"))


def test_row_keeps_the_report_and_the_draws(failure_flight):
    d, res = failure_flight
    row = fly_run(SPEC, d["index"], "ntsmc-nde")
    assert tuple(row) == COLUMNS and len(set(COLUMNS)) == len(COLUMNS)
    assert all(row[k] == res.report[k] for k in REPORT_KEYS)
    assert all(row[k] == d[k] for k in DRAW_KEYS)
    # every report key is kept, except the wall clock (and the two already among the draws)
    assert set(res.report) == set(REPORT_KEYS) | set(WALL_KEYS) | {"model_error", "noise_scale"}
    assert row["seed"] == d["plant_seed"] and row["sim_time_s"] == pytest.approx(d["duration_s"], abs=2e-3)


def test_judgement_of_a_detected_failure(failure_flight):
    d, res = failure_flight
    j = judge(SPEC, d, res.report, res.log)
    rep = res.report
    assert rep["fdd_motor"] == d["rotor"] and rep["false_alarms"] == 0 and not rep["crashed"]
    latency_ms = (j["fdd_switch_s"] - rep["injected_at_s"]) * 1000.0
    assert latency_ms == pytest.approx(rep["fdd_latency_ms"], abs=1e-6)
    assert not j["early_switch"] and not j["wrong_rotor"]
    assert j["max_dev_m"] == rep["max_pos_err_after_fail_m"]
    # survival is the deviation bound's verdict once the rest is right
    assert judge(replace(SPEC, max_deviation_m=j["max_dev_m"] * 1.01), d, rep, res.log)["survived"]
    assert not judge(replace(SPEC, max_deviation_m=j["max_dev_m"] * 0.99), d, rep, res.log)["survived"]


def test_judgement_of_wrong_and_early_switches(failure_flight):
    d, res = failure_flight
    rep, log = res.report, res.log.copy()
    other = d["rotor"] % 4 + 1
    wrong = dict(rep, fdd_motor=other, false_alarms=1, fdd_latency_ms=None)
    log[:, COL["lost"]] = (log[:, COL["lost"]] != 0) * other
    j = judge(SPEC, d, wrong, log)
    assert j["wrong_rotor"] and not j["early_switch"] and not j["survived"]
    t = log[:, COL["t"]]
    log[t >= rep["injected_at_s"] - 0.5, COL["lost"]] = other        # switched half a second early
    j = judge(SPEC, d, wrong, log)
    assert j["early_switch"] and not j["wrong_rotor"] and not j["survived"]
    assert j["fdd_switch_s"] == pytest.approx(rep["injected_at_s"] - 0.5)


def test_fault_free_flight_flies_on_unharmed():
    i = first(False)
    d = draw(SPEC, i)
    res = run_inproc(run_scenario(SPEC, d, "ntsmc-nde"))
    j = judge(SPEC, d, res.report, res.log)
    assert res.report["failed_motor"] is None and res.report["fdd_motor"] is None
    assert j["fdd_switch_s"] is None and not j["early_switch"] and j["survived"]
    t = res.log[:, COL["t"]]
    assert 0.0 < j["max_dev_m"] < 1.0 and t[-1] > d["fail_at"]
    log = res.log.copy()
    log[t >= d["fail_at"], COL["lost"]] = 2                          # a switch without a failure
    j = judge(SPEC, d, dict(res.report, fdd_motor=2, false_alarms=1), log)
    assert j["early_switch"] and not j["survived"]
