"""Fingerprints of a fixed set of flights: proves a refactor changed no flight, to the bit.

    python tools/flight_fingerprint.py [--out FILE] [--compare FILE]

Flies every shipped scenario in process (the compiled loop) with each controller, both
fault-tolerant laws where a rotor fails, several seeds, a ground start, partial loss,
cruise with each rotor and the sliding-mode form (FT_REACH_K), and prints one line per
flight: its name, the sha256 of its whole log (every column, every tick, as float64
bytes) and the number of ticks. ``--compare FILE`` checks against an earlier output and
exits 1 on any difference. Nothing here is tuned or asserted; it only records.
"""
from __future__ import annotations

import argparse
import hashlib
import sys
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

try:   # the layout after the architecture step (issue 10), then the one before it
    from groundstation.harness.scenario.inproc import run_inproc
    from groundstation.harness.scenario.spec import Event, load_scenario
except ImportError:   # pragma: no cover - older checkouts
    from groundstation.scenario.inproc import run_inproc
    from groundstation.scenario.spec import Event, load_scenario


def cases():
    sc_dir = ROOT / "scenarios"
    sudden = load_scenario(sc_dir / "paper_sudden_failure.toml")
    wind = load_scenario(sc_dir / "paper_wind.toml")
    cruise = load_scenario(sc_dir / "cruise_failure.toml")
    hover = load_scenario(sc_dir / "hover.toml")
    for ctl in ("ntsmc", "ntsmc-smd", "ntsmc-nde"):
        for law in ("default", "paper"):
            yield f"sudden/{ctl}/{law}", sudden.with_overrides(controller=ctl, ft_law=law)
        yield f"wind/{ctl}", wind.with_overrides(controller=ctl)
        yield f"hover/{ctl}", hover.with_overrides(controller=ctl)
    for seed in (2, 7, 11, 24, 29):
        yield f"sudden/seed{seed}", sudden.with_overrides(seed=seed)
    yield "sudden/seed7/m4@13.7", sudden.with_overrides(seed=7, fail_motor=4, fail_at=13.7)
    for rotor in (1, 2, 3, 4):
        yield f"cruise/rotor{rotor}", cruise.with_overrides(fail_motor=rotor, fail_at=9.0)
    yield "sudden/reach_k50", replace(sudden, params=sudden.params + (("FT_REACH_K", 50.0),))
    ground = replace(hover, airborne=False, initial_position=(0.0, 0.0, 0.0), duration=15.0,
                     events=(Event(t=8.0, kind="fail", rotor=1),))
    yield "ground/fail1", ground
    partial = replace(hover, events=(Event(t=6.0, kind="fail", rotor=3, effectiveness=0.5),), duration=15.0)
    yield "hover/partial3", partial


def fingerprint(sc) -> tuple[str, int]:
    res = run_inproc(sc)
    return hashlib.sha256(res.log.tobytes()).hexdigest()[:24], len(res.log)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path)
    ap.add_argument("--compare", type=Path)
    args = ap.parse_args(argv)
    lines = []
    for name, sc in cases():
        h, n = fingerprint(sc)
        line = f"{name} {h} {n}"
        print(line, flush=True)
        lines.append(line)
    text = "\n".join(lines) + "\n"
    if args.out:
        args.out.write_text(text)
    if args.compare:
        want = args.compare.read_text().splitlines()
        diff = [(a, b) for a, b in zip(want, lines) if a != b]
        if diff or len(want) != len(lines):
            for a, b in diff:
                print(f"DIFFERS: was {a}\n         now {b}")
            print(f"{len(diff)} of {len(lines)} flights differ")
            return 1
        print(f"all {len(lines)} flights identical to {args.compare}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
