"""Fault campaigns: thousands of randomized flights, on this machine or a Dask cluster.

``groundstation campaign run SPEC.toml --out DIR [--workers N] [--scheduler ADDR] [--runs N]
[--seed N]`` flies every run of a campaign file (:mod:`.spec`) in process (the compiled
loop) on Dask distributed (:mod:`.cluster`), appends each finished run to ``DIR/runs.csv``
(:mod:`.store`: resumable after a kill -9), and writes ``summary.json`` (:mod:`.summary`),
``report.md`` with its figures and ``replay/*.toml`` for every run that did not survive
(:mod:`.report`).  :func:`.cluster.fly` flies any list of scenarios through the same
machinery, for other harness code.

Modules: spec (the file, the draws, the scenario of a run; pure), flights (what a worker
runs), cluster (Dask), store (runs.csv, campaign.json), summary (pure), report, run (the
command's sequence).
"""
from __future__ import annotations

import argparse


def _int_from(lo: int):
    """An argparse type: an integer >= lo."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"must be >= {lo}, got {v}")
        return v
    return parse


def register(sub) -> None:
    """Add ``campaign run`` to the ``groundstation`` subcommands."""
    p = sub.add_parser("campaign", help="fault campaigns: many randomized flights on Dask")
    csub = p.add_subparsers(dest="campaign_cmd", required=True, metavar="COMMAND")
    r = csub.add_parser("run", help="fly (or finish) a campaign; writes runs.csv, summary.json, "
                                    "report.md, figures and replays into --out")
    r.add_argument("spec", help="campaign TOML (see campaigns/)")
    r.add_argument("--out", required=True, metavar="DIR",
                   help="output directory; an existing one with the same campaign is resumed")
    where = r.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_int_from(1), metavar="N",
                       help="local Dask worker processes, one thread each (default: the cores)")
    where.add_argument("--scheduler", metavar="ADDR", help="use the Dask cluster at tcp://HOST:PORT")
    r.add_argument("--runs", type=_int_from(1), metavar="N", help="number of runs (replaces the spec's)")
    r.add_argument("--seed", type=_int_from(0), metavar="N", help="master seed (replaces the spec's)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=cli_run)


def _ms(v, digits: int = 1) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def cli_run(args) -> int:
    """Handler of ``groundstation campaign run``."""
    from dataclasses import replace

    from ...commands import cli_fail
    from .spec import CampaignError, load_campaign

    try:
        spec = load_campaign(args.spec)
        if args.runs is not None:
            spec = replace(spec, runs=args.runs)
        if args.seed is not None:
            spec = replace(spec, seed=args.seed)
        from .run import run_campaign
        s = run_campaign(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                         progress=not args.no_progress)
    except CampaignError as e:
        return cli_fail(e)
    except OSError as e:
        return cli_fail(f"{e.filename or args.out}: {e.strerror or e}")
    ci = s["survival_ci95"]
    rate = "-" if s["survival_rate"] is None else \
        f"{100 * s['survival_rate']:.1f} % (95 % CI {100 * ci[0]:.1f}-{100 * ci[1]:.1f} %)"
    print(f"campaign {spec.name}: {s['runs']} flights ({s['failure_runs']} with a failure), "
          f"survived {s['survived']}/{s['failure_runs']} = {rate}")
    print(f"  crashed {s['crashed']}  false alarms {s['false_alarms']}  wrong rotor {s['wrong_rotor']}  "
          f"missed {s['missed']}  fault-free ok {s['fault_free_ok']}/{s['fault_free_runs']}")
    lat = s["fdd_latency_ms"]
    print(f"  FDD: latency p50 / p95 / max {_ms(lat['p50'])} / {_ms(lat['p95'])} / {_ms(lat['max'])} ms  "
          f"reverts {s['fdd_reverts']}  fdd_margin {_ms(s['fdd_margin'], 2)} "
          f"(max {_ms(s['fdd_stat_max'], 2)})")
    fps = s["flights_per_s"]
    print(f"  {s['flights_this_session']} flown now on {s['workers']} worker thread(s) in "
          f"{s['wall_time_s']:.1f} s" + (f" ({fps:.1f} flights/s)" if fps else ""))
    print(f"  report: {args.out}/report.md  summary: {args.out}/summary.json  "
          f"replays: {s['replays']} in {args.out}/replay/")
    return 0
