"""Two settings of the FT law compared flight by flight on the same draws (issue 13).

    python tools/ft_paired.py BASE.csv NEW.csv [BASE2.csv NEW2.csv ...] [--law default]

Each pair of files is two ``tools/ft_compare.py --dump`` files of the same campaign spec, seed
and runs (and ``--model-error``, if one was given), flown with two settings. Several pairs can be
given, for instance one per tuning seed. Flights are matched by their index. Their draw fields
must agree, or the tool stops and names the file, the flight and the field.

It prints, per pair and over all of them:
* survival under each setting;
* the flights it saves (lost before, survive now) and the flights it loses;
* the exact two-sided sign test (McNemar's) on those flips: the chance of a split at least this
  uneven if the change did nothing (scipy.stats.binomtest, p = 1/2);
* crashes and fly-aways (not crashed, max deviation > 10 m) under each;
* the e = 0.7 p90 of the max deviation under each.

A flight is chaotic: a change of any setting flips some flights both ways. A net gain of a few
flights in thousands is what such noise gives. The sign test says whether the split is
distinguishable from it, before a judging seed is spent on it (docs/evaluation.md).
It does not correct for the selection: a setting picked as the best of many scanned on the same
flights will look better on them than it is. Fifteenth round: FT_SU_T 1.6 s, the best of about 20
settings scanned on the tuning seeds' e = 0.7 draws, saved 8 and lost 1 over those four seeds
(p = 0.039), 4 and 0 on 47320, then 0 and 1 (and two more crashes) on the held-out 80054.
"""

import argparse
import csv
import sys
from dataclasses import dataclass

import numpy as np
from scipy.stats import binomtest

DRAW_FIELDS = ("model_error", "rotor", "speed", "torque", "start", "wind", "fail_at")
OUTCOME_FIELDS = ("crashed", "survived", "max_dev")
FLY_AWAY_M = 10.0


class DumpError(ValueError):
    """A dump file that cannot be read or paired; the message names the file and the line."""


@dataclass(frozen=True)
class Paired:
    """The outcome of one pairing: n flights; survived, crashed, fly-aways under each setting;
    saved (lost -> survived) and lost (survived -> lost); p the sign test's; p90_e07 the e = 0.7
    p90 of the max deviation [m] under each (None without such flights)."""
    n: int
    survived: tuple[int, int]
    saved: int
    lost: int
    p: float
    crashed: tuple[int, int]
    fly_aways: tuple[int, int]
    p90_e07: tuple[float | None, float | None]


def read_dump(path: str, law: str) -> dict[int, dict]:
    """{index: row} of one law's flights in a ``ft_compare --dump`` file."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise DumpError(f"{path}: {e.strerror}") from None
    if not rows:
        raise DumpError(f"{path}: no flights")
    missing = [k for k in ("index", "law", *DRAW_FIELDS, *OUTCOME_FIELDS) if k not in rows[0]]
    if missing:
        raise DumpError(f"{path}: not a ft_compare --dump file, no column {missing[0]!r}")
    out = {}
    for line, r in enumerate(rows, start=2):
        if r["law"] != law:
            continue
        try:
            i = int(r["index"])
            r["max_dev"] = float(r["max_dev"]) if r["max_dev"] not in ("", "None") else float("inf")
            r["model_error"] = float(r["model_error"])
        except ValueError:
            raise DumpError(f"{path} line {line}: index or max_dev or model_error is not a number") from None
        if r["survived"] not in ("True", "False") or r["crashed"] not in ("True", "False"):
            raise DumpError(f"{path} line {line}: survived and crashed must be True or False")
        if i in out:
            raise DumpError(f"{path} line {line}: flight {i} of law {law!r} twice")
        out[i] = r
    if not out:
        raise DumpError(f"{path}: no flight of law {law!r}")
    return out


def pair_flights(base: dict[int, dict], new: dict[int, dict], base_name: str = "BASE",
                 new_name: str = "NEW") -> list[tuple[dict, dict]]:
    """The flights of both files, matched by index; the draw fields must agree."""
    if set(base) != set(new):
        only = sorted(set(base) ^ set(new))[0]
        raise DumpError(f"{base_name} and {new_name} do not hold the same flights (flight {only} is in"
                        f" one only): not the same spec, seed, runs and --model-error")
    pairs = []
    for i in sorted(base):
        b, n = base[i], new[i]
        for k in DRAW_FIELDS:
            if b[k] != n[k]:
                raise DumpError(f"{new_name}: flight {i} has {k} = {n[k]!r}, {base_name} {b[k]!r}:"
                                " not the same draws")
        pairs.append((b, n))
    return pairs


def _outcomes(rows):
    """(survived, crashed, fly-aways, e = 0.7 p90 of the max deviation or None) of one setting."""
    crashed = [r["crashed"] == "True" for r in rows]
    e07 = [r["max_dev"] for r in rows if abs(r["model_error"] - 0.7) < 1e-9]
    return (sum(r["survived"] == "True" for r in rows), sum(crashed),
            sum(not c and r["max_dev"] > FLY_AWAY_M for r, c in zip(rows, crashed)),
            float(np.percentile(e07, 90)) if e07 else None)


def compare(pairs: list[tuple[dict, dict]]) -> Paired:
    """Counts of the pairs (see Paired) and the exact sign test on the flipped flights."""
    saved = sum(b["survived"] == "False" and n["survived"] == "True" for b, n in pairs)
    lost = sum(b["survived"] == "True" and n["survived"] == "False" for b, n in pairs)
    p = binomtest(saved, saved + lost, 0.5).pvalue if saved + lost else 1.0
    ob, on = _outcomes([b for b, _ in pairs]), _outcomes([n for _, n in pairs])
    return Paired(n=len(pairs), survived=(ob[0], on[0]), saved=saved, lost=lost, p=float(p),
                  crashed=(ob[1], on[1]), fly_aways=(ob[2], on[2]), p90_e07=(ob[3], on[3]))


def line(label: str, r: Paired) -> str:
    def p90(v):
        return "-" if v is None else f"{v:.2f}"
    return (f"{label:24s} n {r.n:5d}  survived {r.survived[0]} -> {r.survived[1]}"
            f"  saved {r.saved} lost {r.lost}  sign test p {r.p:.3g}"
            f"  crashed {r.crashed[0]} -> {r.crashed[1]}  fly-aways {r.fly_aways[0]} -> {r.fly_aways[1]}"
            f"  e0.7 p90 {p90(r.p90_e07[0])} -> {p90(r.p90_e07[1])} m")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", metavar="CSV", help="BASE NEW [BASE NEW ...]")
    ap.add_argument("--law", default="default", help="the law's name in the dumps (ft_compare --laws)")
    a = ap.parse_args(argv)
    if len(a.files) % 2:
        ap.error("the files come in pairs: BASE NEW [BASE NEW ...]")
    everything = []
    try:
        for k in range(0, len(a.files), 2):
            bn, nn = a.files[k], a.files[k + 1]
            pairs = pair_flights(read_dump(bn, a.law), read_dump(nn, a.law), bn, nn)
            print(line(nn.rsplit("/", 1)[-1], compare(pairs)))
            everything += pairs
    except DumpError as e:
        print(f"ft_paired: {e}", file=sys.stderr)
        return 2
    if len(a.files) > 2:
        print(line("all", compare(everything)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
