"""The claims of section 4 judged from run metrics (no flight): the verdicts follow the
numbers, a crashed run counts as worse than any that did not crash, every line is one
claim with its numbers."""
from __future__ import annotations

import pytest

from groundstation.harness.reproduce.claims import evaluate_claims, worse_or_crash
from groundstation.harness.reproduce.definitions import CONTROLLER_ORDER, FDD_CLAIM_MS, SUDDEN, WIND


def _run(cn, crashed=False, **kw):
    m = dict(scenario="x", controller=cn, crashed=crashed, crash_time_s=1.0 if crashed else None)
    m.update(kw)
    return m


def _metrics(name, cn, **kw):
    """A run's metrics as analyse_run gives them: the estimator in the loop is the better one."""
    m = dict(scenario=name, controller=cn, crashed=False, crash_time_s=None, failed_motor=2, fdd_motor=2,
             fdd_latency_ms=4.0, false_alarms=0, fdd_switch_s=8.004, injected_at_s=8.0,
             pos_rmse_m=dict(ntsmc=0.30, **{"ntsmc-smd": 0.20, "ntsmc-nde": 0.10})[cn], max_pos_err_m=0.5,
             pos_rmse_wind_m=dict(ntsmc=0.40, **{"ntsmc-smd": 0.30, "ntsmc-nde": 0.20})[cn],
             max_pos_err_wind_m=0.6, chatter_rate_rad_s=dict(ntsmc=0.05, **{"ntsmc-smd": 0.04,
                                                                             "ntsmc-nde": 0.02})[cn],
             chatter_angle_deg=0.1, f_rmse_nde_N=0.1, f_rmse_smd_N=0.2, g_rmse_nde=1.0, g_rmse_smd=2.0)
    m.update(kw)
    return m


def _runs(changes=None):
    """{scenario: {controller: metrics}}; ``changes[(name, cn)]`` overrides some values."""
    changes = changes or {}
    return {name: {cn: _metrics(name, cn, **changes.get((name, cn), {})) for cn in CONTROLLER_ORDER}
            for name in (SUDDEN, WIND)}


def _sweep(f_nde=(0.1, 0.15), f_smd=(0.2, 0.4), g_nde=(1.0, 1.2), g_smd=(2.0, 3.0)):
    def row(i, lv):
        return dict(noise_scale=lv, f_nde_own=f_nde[i], f_smd_own=f_smd[i], g_nde_own=g_nde[i],
                    g_smd_own=g_smd[i], f_nde_open=f_nde[i], f_smd_open=f_smd[i], g_nde_open=g_nde[i],
                    g_smd_open=g_smd[i], crashed="no", any_crashed=False, crashed_keys=[])
    return dict(scenario=WIND, levels=[0.5, 2.0], rows=[row(0, 0.5), row(1, 2.0)])


def _verdicts(claims):
    return {c["id"]: c["verdict"] for c in claims}


def test_crash_rule():
    ok, why = worse_or_crash(_run("a", pos=1.0), _run("b", pos=2.0), "pos")
    assert ok and why == ""
    ok, why = worse_or_crash(_run("a", pos=3.0), _run("b", True, pos=2.0), "pos")
    assert ok and "counted better" in why
    ok, why = worse_or_crash(_run("a", True, pos=0.1), _run("b", pos=2.0), "pos")
    assert not ok
    ok, why = worse_or_crash(_run("a", True, pos=0.1), _run("b", True, pos=2.0), "pos")
    assert not ok and why == "both crashed"
    ok, why = worse_or_crash(_run("a", pos=None), _run("b", pos=2.0), "pos")
    assert not ok and why == "no value"


def test_every_claim_held_when_the_numbers_say_so():
    claims = evaluate_claims(_runs(), _sweep())
    assert [c["id"] for c in claims] == [1, 2, 3, 4, 5, 6]
    assert set(_verdicts(claims).values()) == {"HELD"}
    for c in claims:
        assert c["line"].startswith(f"- **({c['id']}) HELD**: {c['claim']}") and "\n" not in c["line"]
    assert claims[1]["numbers"] == {"ntsmc": 0.30, "ntsmc-smd": 0.20, "ntsmc-nde": 0.10}
    assert claims[5]["numbers"]["increase"]["f_nde_own"] == pytest.approx(0.05)


@pytest.mark.parametrize("change", [dict(fdd_latency_ms=FDD_CLAIM_MS + 0.5), dict(false_alarms=1),
                                    dict(fdd_motor=3), dict(fdd_latency_ms=None)])
def test_fdd_claim_needs_the_right_rotor_in_time_without_false_alarms(change):
    v = _verdicts(evaluate_claims(_runs({(SUDDEN, "ntsmc-smd"): change}), _sweep()))
    assert v[1] == "NOT HELD" and v[2] == "HELD"


def test_a_larger_error_of_one_variant_fails_claims_2_and_4_separately():
    v = _verdicts(evaluate_claims(_runs({(SUDDEN, "ntsmc-nde"): dict(pos_rmse_m=0.31)}), _sweep()))
    assert v[2] == "NOT HELD" and v[4] == "HELD"
    v = _verdicts(evaluate_claims(_runs({(WIND, "ntsmc-smd"): dict(pos_rmse_wind_m=0.5)}), _sweep()))
    assert v[2] == "HELD" and v[4] == "NOT HELD"


def test_a_crashed_baseline_counts_as_worse_and_is_named():
    crashed = dict(crashed=True, crash_time_s=9.5, pos_rmse_m=0.01)
    claims = evaluate_claims(_runs({(SUDDEN, "ntsmc"): crashed}), _sweep())
    c2 = claims[1]
    assert c2["verdict"] == "HELD" and "counted better" in c2["detail"]
    assert "Depends on crashed run(s): paper_sudden_failure/ntsmc at 9.50 s" in c2["detail"]


def test_chattering_and_estimation_claims_follow_their_numbers():
    v = _verdicts(evaluate_claims(_runs({(WIND, "ntsmc-nde"): dict(chatter_rate_rad_s=0.045)}), _sweep()))
    assert v[3] == "NOT HELD"
    v = _verdicts(evaluate_claims(_runs({(WIND, "ntsmc-nde"): dict(g_rmse_nde=2.5)}), _sweep()))
    assert v[5] == "NOT HELD"
    v = _verdicts(evaluate_claims(_runs(), _sweep(g_nde=(1.0, 3.0))))   # NDE's RMSE grows faster
    assert v[6] == "NOT HELD"
    assert 6 not in _verdicts(evaluate_claims(_runs(), None))          # no sweep, no claim 6
