"""``reproduce()``: plan the runs, fly them, analyse, judge the claims, draw, write."""
from __future__ import annotations

import math
import time
from pathlib import Path

from .claims import evaluate_claims
from .definitions import (CLAIM_FIRST_SEED, CLAIM_SEEDS, DEFAULT_NOISE_LEVELS, DEFINITIONS,
                          ReproduceError)
from .figures import write_figures
from .metrics import sweep_rows
from .paired import paired_claims
from .provenance import run_meta, scenario_meta
from .report import write_report
from .runs import Flyer, RunSet, check_transport, fly_on_cluster, fly_runs, paper_scenarios, plan_runs


def reproduce(out_dir, seed: int = 1, transport: str = "inproc",
              noise_levels=DEFAULT_NOISE_LEVELS, *, quick: bool = False, workers: int = 2,
              seeds: int = CLAIM_SEEDS, first_seed: int = CLAIM_FIRST_SEED, scheduler: str | None = None,
              progress=None, fly: Flyer | None = None) -> dict:
    """Fly the paper's scenarios and the noise sweep, write report.md, results.json, figures.

    out_dir:      directory to write into (created).
    seed:         seed of the example flights of the tables and figures (model-error draw,
                  sensor noise).
    seeds, first_seed: the claims are judged over the seeds first_seed .. first_seed + seeds - 1,
                  each flown by every controller (paired), with 95 % intervals
                  (:mod:`.paired`); one seed gives no verdict.
    transport:    "inproc" or "udp" (groundstation.harness.scenario.udp.run_udp_full, which returns the
                  log too; the UDP runs are flown one at a time).
    noise_levels: sensor-noise scales (x the default sigmas) of the sweep of the wind scenario.
    quick:        shortened runs (sudden failure 11.5 s, wind 12 s with the wind at 5-10 s); for tests.
    workers:      Dask worker processes flying the runs (a LocalCluster), or
    scheduler:    the address of a running Dask cluster (``tcp://HOST:8786``).
    progress:     optional callable(metrics_dict) after each run.
    fly:          what flies the planned runs (:data:`.runs.Flyer`); default
                  :func:`.runs.fly_on_cluster` (in process for UDP or one worker).
    Returns the results dict (the content of results.json).
    """
    t_start = time.perf_counter()
    check_transport(transport)
    if int(workers) < 1:
        raise ReproduceError(f"--workers must be at least 1, got {workers}")
    if int(seeds) < 1:
        raise ReproduceError(f"--seeds must be at least 1, got {seeds}")
    levels = tuple(sorted(float(x) for x in noise_levels))
    if not levels or any(not (math.isfinite(x) and x >= 0) for x in levels):
        raise ReproduceError(f"noise levels must be finite and >= 0, got {noise_levels!r}")
    if len(set(levels)) != len(levels):
        raise ReproduceError(f"noise levels repeat: {noise_levels!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    progress = progress or (lambda m: None)
    scs = paper_scenarios(seed, quick)
    claim_seeds = list(range(int(first_seed), int(first_seed) + int(seeds)))
    seed_scs = {s: (scs if s == seed else paper_scenarios(s, quick)) for s in claim_seeds}

    specs = plan_runs(scs, levels, transport)
    specs += [sp for s, ss in seed_scs.items() if s != seed for sp in plan_runs(ss, levels, transport, keep_logs=False)]
    if fly is None:
        if transport == "udp" or (int(workers) == 1 and scheduler is None):
            results = fly_runs(specs, progress)
        else:
            results = fly_on_cluster(specs, progress, workers=None if scheduler else int(workers),
                                     scheduler=scheduler)
    else:
        results = fly(specs, progress)
    t_runs = time.perf_counter() - t_start

    rs = RunSet.collect(scs, levels, results)
    sweep = sweep_rows(levels, rs.sweep_runs)
    example = evaluate_claims(rs.runs, sweep)
    by_seed = {s: RunSet.collect(ss, levels, results) for s, ss in seed_scs.items()}
    claims = paired_claims({s: r.runs for s, r in by_seed.items()},
                           {s: sweep_rows(levels, r.sweep_runs) for s, r in by_seed.items()})
    figs = write_figures(out, scs, rs, sweep)

    meta = run_meta(out=out, seed=seed, transport=transport, quick=quick, workers=workers, levels=levels,
                    scs=scs, n_runs=len(specs), run_wall_s=t_runs,
                    sim_time_s=sum(o.metrics["flown_s"] for o in results.values()))
    results_doc = dict(
        meta=meta, definitions=DEFINITIONS,
        scenarios={name: dict(parameters=scenario_meta(sc), runs=rs.runs[name]) for name, sc in scs.items()},
        noise_sweep=dict(sweep, runs={f"{lv:g}": rs.sweep_runs[lv] for lv in levels}),
        claims=claims, claim_seeds=claim_seeds, example_comparisons=example, figures=figs, tables=[],
    )
    write_report(out, results_doc, scs, lambda: time.perf_counter() - t_start)
    return results_doc
