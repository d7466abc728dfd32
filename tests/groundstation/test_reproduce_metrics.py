"""Metrics of one run and of the noise sweep: the true inner-loop disturbance against the
logged rates, the numbers of a short flight recomputed from its log, the sweep's rows."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from groundstation.harness.reproduce.definitions import CONTROLLER_ORDER, QUICK_WIND_WINDOW, SUDDEN, WIND
from groundstation.harness.reproduce.metrics import analyse_run, inner_loop_truth, sweep_rows, wind_window
from groundstation.harness.reproduce.runs import paper_scenarios
from groundstation.harness.scenario.inproc import run_inproc
from groundstation.harness.scenario.spec import REPO_ROOT, load_scenario


@pytest.fixture(scope="module")
def hover():
    """No model error, no torque, no failure, 1.5 s."""
    sc = load_scenario(REPO_ROOT / "scenarios" / "hover.toml")
    sc = dataclasses.replace(sc, duration=1.5, model_error=0.0, events=(), noise_scale=1.0)
    return sc, run_inproc(sc)


def test_inner_loop_truth_is_zero_for_an_exact_model(hover):
    """The nominal model explains everything."""
    sc, res = hover
    g, check = inner_loop_truth(sc, res.log)
    assert g.shape == (len(res.log), 3)
    healthy = res.column("lost") == 0      # (a false FDD alarm would rightly leave a residual)
    assert healthy.sum() > 100
    assert np.abs(g[healthy]).max() < 1e-9
    assert check is not None and check < 0.05   # the analytic omega_dot matches the logged rates


def test_inner_loop_truth_matches_the_logged_rates_with_model_error():
    sc = paper_scenarios(seed=3, quick=True)[SUDDEN]
    sc = dataclasses.replace(sc, duration=3.0)
    res = run_inproc(sc)
    g, check = inner_loop_truth(sc, res.log)
    assert np.abs(g).max() > 0.1          # 70 % model error leaves something unexplained
    assert check < 0.1


def test_analyse_run_recomputes_the_log(hover):
    sc, res = hover
    m, g = analyse_run(sc, res)
    err = np.linalg.norm(np.column_stack([res.column(f"true_{k}") - res.column(f"ref_{k}") for k in "xyz"]),
                         axis=1)
    assert m["pos_rmse_m"] == pytest.approx(np.sqrt(np.mean(err ** 2)), rel=1e-12)
    assert m["max_pos_err_m"] == pytest.approx(err.max(), rel=1e-12)
    assert m["flown_s"] == pytest.approx(sc.duration) and not m["crashed"] and m["crash_time_s"] is None
    assert m["wind_window_s"] is None and "pos_rmse_wind_m" not in m
    # chattering is measured from 2 s after the failure (here: from 2 s): nothing in 1.5 s
    assert m["chatter_window_s"][0] == 2.0 and m["chatter_rate_rad_s"] is None
    est = res.column("t") >= 1.0 - 1e-9
    ef = np.column_stack([res.column(f"fnde_{k}") - res.column(f"wind_{k}") for k in "xy"])[est]
    assert m["f_rmse_nde_N"] == pytest.approx(np.sqrt(np.mean(ef ** 2)), rel=1e-12)
    assert g.shape == (len(res.log), 3)


def test_wind_window():
    full, quick = paper_scenarios(seed=5), paper_scenarios(seed=5, quick=True)
    assert wind_window(full[WIND]) == (40.0, 50.0)
    assert wind_window(quick[WIND]) == QUICK_WIND_WINDOW
    assert wind_window(full[SUDDEN]) is None


def _metrics(cn, crashed=False, base=0.0):
    return dict(controller=cn, crashed=crashed, crash_time_s=3.25 if crashed else None,
                f_rmse_nde_N=base + 0.1, f_rmse_smd_N=base + 0.2, g_rmse_nde=base + 1.0,
                g_rmse_smd=base + 2.0)


def test_sweep_rows_take_each_estimator_from_its_own_loop():
    runs = {0.5: {cn: _metrics(cn, base=i) for i, cn in enumerate(CONTROLLER_ORDER)},
            2.0: {cn: _metrics(cn, crashed=cn == "ntsmc-smd") for cn in CONTROLLER_ORDER}}
    sweep = sweep_rows((0.5, 2.0), runs)
    assert sweep["scenario"] == WIND and sweep["levels"] == [0.5, 2.0]
    lo, hi = sweep["rows"]
    nde, smd, ol = (CONTROLLER_ORDER.index(c) for c in ("ntsmc-nde", "ntsmc-smd", "ntsmc"))
    assert lo["f_nde_own"] == nde + 0.1 and lo["g_smd_own"] == smd + 2.0 and lo["f_smd_open"] == ol + 0.2
    assert lo["crashed"] == "no" and not lo["any_crashed"] and lo["crashed_keys"] == []
    assert hi["crashed"] == "ntsmc-smd at 3.25 s" and hi["any_crashed"]
    assert set(hi["crashed_keys"]) == {"f_smd_own", "g_smd_own"}
