"""The FT law against the phase of the paper's extra torque at the failure (issue 13, third round).

    python tools/ft_phase_scan.py [--seeds 10] [--model-error 0] [--phases 16] [--axes pqr]
        [--workers 2] [--set NAME=VALUE ...]

Flies a hovering vehicle (scenario seeds --seeds, model error --model-error) that loses each
rotor at fail-at times 5 s + k 2 pi / N (k = 0..N-1, N = --phases: one period of the torque
over N phases), under the paper's inner-loop torque (0.01 sin t, 0.01 cos t, 0.01 sin t) N m
from t = 0 (sitl_plant/disturbances.py paper_failure_torque_params), or only its components
on --axes (p, q, r: the roll, pitch and yaw parts; the others zeroed), and prints per rotor
the max deviation after the failure of each phase (a crash counts as 1,000 m), its mean
(each capped at 10 m) and max.  What it showed: the roll and yaw parts are in phase (both
sin t), so for rotor 4 the phase whose roll part adds to the lost rotor's kick is the one
whose yaw part slows the spin-up; for rotor 2 the two are half a period apart, for rotors 1
and 3 (pitch part cos t) a quarter (docs/fault_tolerant_law.md, "Third round").
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from multiprocessing import Pool
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import sitl_plant.events as plant_events  # noqa: E402
from groundstation.harness.scenario import inproc  # noqa: E402
from groundstation.harness.scenario.spec import parse_scenario  # noqa: E402
from sitl_plant.disturbances import PAPER_FAILURE_TORQUE_AMPLITUDE, torque_params  # noqa: E402

CRASH_M = 1e3
CAP_M = 10.0


def fail_times(phases: int, t0: float = 5.0) -> list[float]:
    """The failure times [s]: one period (2 pi s) of the torque over phases steps from t0."""
    return [t0 + 2.0 * math.pi * k / phases for k in range(phases)]


def masked_torque(axes: str):
    """A paper_failure_torque_params with only the components on axes ('p', 'q', 'r') kept."""
    keep = tuple(1.0 if a in axes else 0.0 for a in "pqr")

    def paper(t_on: float = 8.0, t_off: float = math.inf,
              amplitude: float = PAPER_FAILURE_TORQUE_AMPLITUDE):
        return torque_params(amplitude=tuple(amplitude * k for k in keep), omega=(1.0, 1.0, 1.0),
                             phase=(0.0, 0.5 * math.pi, 0.0), t_on=t_on, t_off=t_off)
    return paper


def scenario(rotor: int, fail_at: float, seed: int, model_error: float, params):
    """Hover at 2.5 m, the paper's torque from t = 0, rotor lost at fail_at, 12 s after it."""
    data = {"name": "ft_phase_scan", "duration": fail_at + 12.0, "seed": seed, "controller": "ntsmc-nde",
            "model_error": model_error, "initial": {"position": [0.0, 0.0, 2.5], "airborne": True},
            "events": [{"t": fail_at, "kind": "fail", "rotor": rotor},
                       {"t": 0.0, "kind": "torque", "form": "paper",
                        "amplitude": PAPER_FAILURE_TORQUE_AMPLITUDE, "t_on": 0.0}]}
    sc = parse_scenario(data)
    return replace(sc, params=sc.params + tuple(params))


def fly(job):
    rotor, fail_at, seed, model_error, axes, params = job
    plant_events.paper_failure_torque_params = masked_torque(axes)
    r = inproc.run_inproc(scenario(rotor, fail_at, seed, model_error, params)).report
    dev = CRASH_M if r["crashed"] else r["max_pos_err_after_fail_m"]
    return rotor, fail_at, seed, dev, r["fdd_motor"] == rotor


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="10")
    ap.add_argument("--model-error", type=float, default=0.0)
    ap.add_argument("--phases", type=int, default=16)
    ap.add_argument("--axes", default="pqr", help="torque components kept: any of p, q, r")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    a = ap.parse_args(argv)
    if not a.axes or set(a.axes) - set("pqr"):
        ap.error("--axes takes letters of p, q, r")
    params = [(k, float(v)) for k, v in (s.split("=", 1) for s in a.set)]
    seeds = [int(s) for s in a.seeds.split(",")]
    jobs = [(ro, fa, sd, a.model_error, a.axes, params) for sd in seeds for ro in (1, 2, 3, 4)
            for fa in fail_times(a.phases)]
    with Pool(a.workers) as pool:
        out = pool.map(fly, jobs, chunksize=4)
    print(f"seeds {seeds} e {a.model_error} axes {a.axes} set {params}; fail at 5 s + k 2 pi / {a.phases}")
    for ro in (1, 2, 3, 4):
        d = [o[3] for o in out if o[0] == ro]
        wrong = sum(not o[4] for o in out if o[0] == ro)
        print(f"rotor {ro}: mean {np.mean(np.minimum(d, CAP_M)):.2f} max {max(d):.2f} m"
              f"{f' ({wrong} wrong or missed detections)' if wrong else ''} | "
              + " ".join(f"{x:.1f}" for x in d))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
