"""``groundstation reproduce``: the subcommand (registered by :func:`register`)."""
from __future__ import annotations

from pathlib import Path

from .core import reproduce
from .definitions import ReproduceError
from .runs import TRANSPORTS


def register(sub) -> None:
    p = sub.add_parser("reproduce",
                       help="fly the paper's section 4 and write report.md, results.json, figures")
    p.add_argument("--out", default="reproduce", metavar="DIR", help="output directory (default ./reproduce)")
    p.add_argument("--seed", type=int, default=1, help="seed of every run (default 1)")
    p.add_argument("--transport", choices=list(TRANSPORTS), default="inproc")
    p.add_argument("--workers", type=int, default=2, help="processes flying the runs (default 2)")
    p.add_argument("--quick", action="store_true",
                   help="shortened runs (a smoke test, not the paper's numbers)")
    p.set_defaults(func=cli_main)


def cli_main(args) -> int:
    """Handler of `groundstation reproduce` (see :func:`register`)."""
    from ...commands import cli_fail

    def progress(m):
        st = f"CRASHED at {m['crash_time_s']:.2f} s" if m["crashed"] else "ok"
        print(f"  {m['scenario']:<22} {m['controller']:<10} noise {m['noise_scale']:g}x  {st:<20} "
              f"({m['wall_time_s']:.2f} s wall)", flush=True)

    print(f"reproduce: flying the paper's scenarios into {args.out} ...", flush=True)
    try:
        doc = reproduce(args.out, seed=args.seed, transport=args.transport, quick=args.quick,
                        workers=args.workers, progress=progress)
    except ReproduceError as e:
        return cli_fail(e)
    for c in doc["claims"]:
        print(f"  claim ({c['id']}) {c['verdict']}")
    out = Path(args.out)
    print(f"report: {out / 'report.md'}\nresults: {out / 'results.json'}\n"
          f"figures: {len(doc['figures'])} PNG in {out}\n"
          f"total {doc['meta']['total_wall_s']:.1f} s")
    return 0
