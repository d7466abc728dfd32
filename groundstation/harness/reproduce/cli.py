"""``groundstation reproduce``: the subcommand (registered by :func:`register`)."""
from __future__ import annotations

from pathlib import Path

from .core import reproduce
from .definitions import CLAIM_FIRST_SEED, CLAIM_SEEDS, ReproduceError
from .runs import TRANSPORTS


def register(sub) -> None:
    p = sub.add_parser("reproduce",
                       help="fly the paper's section 4 and write report.md, results.json, figures")
    p.add_argument("--out", default="reproduce", metavar="DIR", help="output directory (default ./reproduce)")
    p.add_argument("--seed", type=int, default=1,
                   help="seed of the example flights of the tables and figures (default 1)")
    p.add_argument("--seeds", type=int, default=CLAIM_SEEDS, metavar="N",
                   help=f"judge the claims over N seeds, paired (default {CLAIM_SEEDS})")
    p.add_argument("--first-seed", type=int, default=CLAIM_FIRST_SEED, metavar="S",
                   help=f"the claims' seeds are S .. S+N-1 (default {CLAIM_FIRST_SEED})")
    p.add_argument("--transport", choices=list(TRANSPORTS), default="inproc")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=2, help="local Dask worker processes (default 2)")
    where.add_argument("--scheduler", metavar="ADDR", help="use the Dask cluster at tcp://HOST:PORT")
    p.add_argument("--quick", action="store_true",
                   help="shortened runs (a smoke test, not the paper's numbers)")
    p.set_defaults(func=cli_main)


def cli_main(args) -> int:
    """Handler of `groundstation reproduce` (see :func:`register`)."""
    from ...commands import cli_fail

    flown = [0]

    def progress(m):
        # every run of the example seed and every crash in full; the other seeds as a count
        flown[0] += 1
        if m["seed"] == args.seed or m["crashed"]:
            st = f"CRASHED at {m['crash_time_s']:.2f} s" if m["crashed"] else "ok"
            print(f"  seed {m['seed']:<4} {m['scenario']:<22} {m['controller']:<10} noise {m['noise_scale']:g}x"
                  f"  {st:<20} ({m['wall_time_s']:.2f} s wall)", flush=True)
        elif flown[0] % 50 == 0:
            print(f"  {flown[0]} runs flown", flush=True)

    print(f"reproduce: flying the paper's scenarios into {args.out} ...", flush=True)
    try:
        doc = reproduce(args.out, seed=args.seed, transport=args.transport, quick=args.quick,
                        workers=args.workers, seeds=args.seeds, first_seed=args.first_seed,
                        scheduler=args.scheduler, progress=progress)
    except ReproduceError as e:
        return cli_fail(e)
    seeds = doc["claim_seeds"]
    print(f"claims over seeds {seeds[0]}-{seeds[-1]} ({len(seeds)}, paired):")
    for c in doc["claims"]:
        print(f"  claim ({c['id']}) {c['verdict']}")
    out = Path(args.out)
    print(f"report: {out / 'report.md'}\nresults: {out / 'results.json'}\n"
          f"figures: {len(doc['figures'])} PNG in {out}\n"
          f"total {doc['meta']['total_wall_s']:.1f} s")
    return 0
