"""``reproduce()``: plan the runs, fly them, analyse, judge the claims, draw, write."""
from __future__ import annotations

import math
import time
from pathlib import Path

from .claims import evaluate_claims
from .definitions import DEFAULT_NOISE_LEVELS, DEFINITIONS, ReproduceError
from .figures import write_figures
from .metrics import sweep_rows
from .provenance import run_meta, scenario_meta
from .report import write_report
from .runs import Flyer, RunSet, check_transport, fly_runs, paper_scenarios, plan_runs


def reproduce(out_dir, seed: int = 1, transport: str = "inproc",
              noise_levels=DEFAULT_NOISE_LEVELS, *, quick: bool = False, workers: int = 2,
              progress=None, fly: Flyer | None = None) -> dict:
    """Fly the paper's scenarios and the noise sweep, write report.md, results.json, figures.

    out_dir:      directory to write into (created).
    seed:         seed of every run (model-error draw, sensor noise).
    transport:    "inproc" or "udp" (groundstation.harness.scenario.udp.run_udp_full, which returns the
                  log too; the UDP runs are flown one at a time).
    noise_levels: sensor-noise scales (x the default sigmas) of the sweep of the wind scenario.
    quick:        shortened runs (sudden failure 11.5 s, wind 12 s with the wind at 5-10 s); for tests.
    workers:      processes flying the runs (2 on this machine).
    progress:     optional callable(metrics_dict) after each run.
    fly:          what flies the planned runs (:data:`.runs.Flyer`); default :func:`.runs.fly_runs`
                  on ``workers`` local processes.
    Returns the results dict (the content of results.json).
    """
    t_start = time.perf_counter()
    check_transport(transport)
    if int(workers) < 1:
        raise ReproduceError(f"--workers must be at least 1, got {workers}")
    levels = tuple(sorted(float(x) for x in noise_levels))
    if not levels or any(not (math.isfinite(x) and x >= 0) for x in levels):
        raise ReproduceError(f"noise levels must be finite and >= 0, got {noise_levels!r}")
    if len(set(levels)) != len(levels):
        raise ReproduceError(f"noise levels repeat: {noise_levels!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    progress = progress or (lambda m: None)
    scs = paper_scenarios(seed, quick)

    specs = plan_runs(scs, levels, transport)
    if fly is None:
        results = fly_runs(specs, progress, workers)
    else:
        results = fly(specs, progress)
    t_runs = time.perf_counter() - t_start

    rs = RunSet.collect(scs, levels, results)
    sweep = sweep_rows(levels, rs.sweep_runs)
    claims = evaluate_claims(rs.runs, sweep)
    figs = write_figures(out, scs, rs, sweep)

    meta = run_meta(out=out, seed=seed, transport=transport, quick=quick, workers=workers, levels=levels,
                    scs=scs, n_runs=len(specs), run_wall_s=t_runs,
                    sim_time_s=sum(o.metrics["flown_s"] for o in results.values()))
    results_doc = dict(
        meta=meta, definitions=DEFINITIONS,
        scenarios={name: dict(parameters=scenario_meta(sc), runs=rs.runs[name]) for name, sc in scs.items()},
        noise_sweep=dict(sweep, runs={f"{lv:g}": rs.sweep_runs[lv] for lv in levels}),
        claims=claims, figures=figs, tables=[],
    )
    write_report(out, results_doc, scs, lambda: time.perf_counter() - t_start)
    return results_doc
