"""Reproduce section 4 of the paper (Hou, Lu, Tu 2020) with one call.

``reproduce(out_dir)`` flies the paper's two scenarios (``scenarios/paper_sudden_failure.toml``
and ``scenarios/paper_wind.toml``) with each of the three controllers (``ntsmc``,
``ntsmc-smd``, ``ntsmc-nde``), seeded and with sensor noise on, then a noise sweep of the
wind scenario, and writes into ``out_dir``:

* ``report.md``   what was run, one flight table and one estimation table per scenario,
                  the noise-sweep table, and one line per claim of section 4 with HELD or
                  NOT HELD and the numbers behind the verdict;
* ``results.json`` every number of those tables (and the per-component values behind them);
* ``fig_*.png``   figures mirroring the paper's Figs 4-12 and the noise-sweep plot.

Every number comes from the runs of the call; nothing is typed in.  The definitions of
the metrics are in :data:`DEFINITIONS` (also written into the report).  Command line:
``groundstation reproduce [--out DIR] [--seed N] [--transport inproc|udp]``.

One job a module: :mod:`.definitions` (what is measured, the thresholds), :mod:`.runs`
(which flights, flying them: the seam for another runner), :mod:`.metrics` (one run's
numbers, the noise sweep), :mod:`.claims` (the verdicts), :mod:`.tables`, :mod:`.figures`,
:mod:`.provenance` (versions, git, the scenarios as flown), :mod:`.report` (report.md,
results.json), :mod:`.core` (``reproduce``), :mod:`.cli` (the subcommand).
"""
from .claims import evaluate_claims, worse_or_crash
from .cli import cli_main, register
from .core import reproduce
from .definitions import (CHATTER_HP_HZ, CHATTER_SETTLE_S, CONTROLLER_ORDER, DAGGER, DEFAULT_NOISE_LEVELS,
                          DEFINITIONS, EST_START_S, FDD_CLAIM_MS, QUICK_WIND_WINDOW, SCENARIO_FILES, SUDDEN,
                          WIND, ReproduceError)
from .metrics import analyse_run, inner_loop_truth, sweep_rows, wind_window
from .report import jsonable
from .runs import RunOutcome, RunSet, RunSpec, fly_one, fly_runs, paper_scenarios, plan_runs

__all__ = [
    "reproduce", "paper_scenarios", "evaluate_claims", "analyse_run", "inner_loop_truth", "register",
    "cli_main",
    "ReproduceError", "plan_runs", "fly_one", "fly_runs", "RunSpec", "RunOutcome", "RunSet", "sweep_rows",
    "wind_window", "worse_or_crash", "jsonable", "CONTROLLER_ORDER", "SCENARIO_FILES", "SUDDEN", "WIND",
    "DEFAULT_NOISE_LEVELS", "EST_START_S", "CHATTER_HP_HZ", "CHATTER_SETTLE_S", "FDD_CLAIM_MS",
    "QUICK_WIND_WINDOW", "DEFINITIONS", "DAGGER",
]
