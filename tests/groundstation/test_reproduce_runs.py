"""The runs of the reproduction: the paper's scenarios (quick mode keeps their set-up), the
plan (every scenario and controller, the sweep, shared runs flown once, long runs first),
the transports, and a failed run named in the error."""
from __future__ import annotations

import dataclasses

import pytest

from groundstation.harness.reproduce.definitions import CONTROLLER_ORDER, SUDDEN, WIND, ReproduceError
from groundstation.harness.reproduce.runs import (RunSpec, check_transport, fly_one, fly_runs,
                                                  paper_scenarios, plan_runs)


def test_quick_scenarios_keep_the_paper_setup():
    full = paper_scenarios(seed=5)
    quick = paper_scenarios(seed=5, quick=True)
    assert full[SUDDEN].duration == 28.0 and full[WIND].duration == 60.0
    for name in (SUDDEN, WIND):
        assert quick[name].seed == 5 and quick[name].model_error == full[name].model_error
        assert quick[name].failure.rotor == 2 and quick[name].duration < full[name].duration
        assert full[name].noise_scale > 0 and quick[name].noise_scale == full[name].noise_scale


def test_plan_shares_the_runs_at_the_scenarios_own_noise():
    scs = paper_scenarios(seed=2, quick=True)
    own = scs[WIND].noise_scale
    specs = plan_runs(scs, (0.5, own, 4.0), "inproc")
    keys = [s.key for s in specs]
    assert len(keys) == len(set(keys)) == 2 * 3 + 2 * 3          # the wind runs at `own` are not flown twice
    assert ({k for k in keys if k[1] == SUDDEN}
            == {(2, SUDDEN, cn, scs[SUDDEN].noise_scale) for cn in CONTROLLER_ORDER})
    assert ({k for k in keys if k[1] == WIND}
            == {(2, WIND, cn, lv) for cn in CONTROLLER_ORDER for lv in (0.5, own, 4.0)})
    assert all(s.keep_log == (s.key[3] == scs[s.key[1]].noise_scale) for s in specs)
    assert all(s.scenario.controller == s.key[2] and s.scenario.noise_scale == s.key[3] for s in specs)
    assert not any(s.keep_log for s in plan_runs(scs, (0.5,), "inproc", keep_logs=False))
    assert all(s.transport == "inproc" and s.scenario.seed == 2 for s in specs)
    durations = [s.scenario.duration for s in specs]
    assert durations == sorted(durations, reverse=True)            # long runs first


def test_transports():
    check_transport("inproc")
    check_transport("udp")
    with pytest.raises(ReproduceError, match="'tcp' is not one of inproc, udp"):
        check_transport("tcp")


def test_a_failed_run_is_named():
    sc = paper_scenarios(quick=True)[SUDDEN]
    spec = RunSpec((1, SUDDEN, "ntsmc", 1.0), dataclasses.replace(sc, airframe="/nonexistent/airframe.toml"),
                   "inproc", True)
    with pytest.raises(ReproduceError, match=r"run paper_sudden_failure / ntsmc / noise 1x / seed 1 failed: "):
        fly_one(spec)


def test_fly_runs_in_this_process_reports_each_run():
    sc = dataclasses.replace(paper_scenarios(quick=True)[SUDDEN], duration=0.5)
    specs = [RunSpec((1, SUDDEN, "ntsmc", sc.noise_scale), sc.with_overrides(controller="ntsmc"), "inproc",
                     True),
             RunSpec((1, SUDDEN, "ntsmc-nde", sc.noise_scale), sc.with_overrides(controller="ntsmc-nde"),
                     "inproc", False)]
    seen = []
    out = fly_runs(specs, seen.append)
    assert set(out) == {s.key for s in specs} and [m["controller"] for m in seen] == ["ntsmc", "ntsmc-nde"]
    kept, dropped = out[specs[0].key], out[specs[1].key]
    assert kept.log.shape[0] == 250 and kept.g_true.shape == (250, 3) and kept.metrics["flown_s"] == 0.5
    assert dropped.log is None and dropped.g_true is None and dropped.metrics["controller"] == "ntsmc-nde"


def test_fly_on_cluster_gives_what_this_process_gives():
    from groundstation.harness.reproduce.runs import fly_on_cluster
    sc = dataclasses.replace(paper_scenarios(quick=True)[SUDDEN], duration=0.4)
    specs = [RunSpec((s, SUDDEN, cn, sc.noise_scale), sc.with_overrides(controller=cn, seed=s), "inproc", False)
             for s in (1, 2) for cn in ("ntsmc", "ntsmc-nde")]
    seen = []
    on_dask = fly_on_cluster(specs, seen.append, workers=2)
    here = fly_runs(specs, lambda m: None)
    assert set(on_dask) == set(here) and len(seen) == 4
    for k in here:
        a, b = on_dask[k].metrics, here[k].metrics
        def same(m):
            return {x: v for x, v in m.items() if x not in ("wall_time_s", "realtime_factor")}
        assert same(a) == same(b)
