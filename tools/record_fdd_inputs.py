"""Record the FDD's inputs over an in-process flight, for a replay through ``fdd.detect`` alone.

    python tools/record_fdd_inputs.py --seed 0 --rotor 2 --model-error 0 --fail-at 2.0656 --out F.npz

Flies ``scenarios/hover.toml`` from the ground (take-off to 2.5 m), loses ``--rotor`` at
``--fail-at`` s, and records per control tick, from the last tick on the ground to the failure
+ 60 ms, what the core passes to ``autopilot.estimation.fdd.detect`` (docs/fdd.md): the
measurement vector (16, paper frame), the thrust scale, the inertia the FDD's model uses (3,
kg m^2), the loss gain, the model-error prior, the controller time [s] and whether in the air;
plus the Kalman gains. It checks that a replay of those inputs gives the core's FDD state bit
for bit at every tick before it writes ``--out`` (npz: ``inputs`` (ticks, 24), ``kal``,
``t_fail``, ``rotor``). tests/data/fdd_takeoff_losses.npz was made with it (test_estimation).
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import autopilot.vehicle as vehicle  # noqa: E402
from autopilot import params as pp  # noqa: E402
from autopilot.core import CONTROL_RATE_HZ  # noqa: E402
from autopilot.core import layout as L  # noqa: E402
from autopilot.estimation import effectiveness as effm  # noqa: E402
from autopilot.estimation import fdd  # noqa: E402
from groundstation.harness.scenario.inproc import run_inproc  # noqa: E402
from groundstation.harness.scenario.spec import Event, load_scenario  # noqa: E402

# columns of a recorded tick
MEAS = slice(0, 16)
KAPPA, INERTIA, GAIN, SD, T, INAIR = 16, slice(17, 20), 20, 21, 22, 23
N_COLS = 24


def replay(inputs: np.ndarray, kal: np.ndarray, prm: np.ndarray, on_tick=None) -> np.ndarray:
    """The FDD state after the recorded ticks, run through fdd.detect as the core runs it (reset
    on the ground); ``on_tick(k, rotor_found, st)`` after each tick."""
    st = np.zeros(fdd.F_N)
    fdd.fdd_reset(st)
    work = np.zeros(fdd.FDD_WORK_N)
    for k, r in enumerate(inputs):
        if r[INAIR] == 0.0:
            fdd.fdd_reset(st)
        found = fdd.detect(st, r[12:16], r[MEAS], kal, r[KAPPA], r[INERTIA], r[INAIR] != 0.0, r[GAIN], r[SD],
                           r[T], prm, 1.0 / CONTROL_RATE_HZ, work)
        if on_tick is not None:
            on_tick(k, found, st)
    return st


def record(seed: int, rotor: int, model_error: float, fail_at: float):
    """(inputs, kal, prm, FDD states per tick) of the flight described in the module doc."""
    sc = load_scenario(ROOT / "scenarios" / "hover.toml")
    sc = replace(sc, airborne=False, initial_position=(0.0, 0.0, 0.0), duration=fail_at + 0.06, seed=seed,
                 model_error=model_error, events=(Event(t=fail_at, kind="fail", rotor=rotor),))
    rows, states, last = [], [], {}
    step = vehicle.Autopilot.step

    def recording_step(self, meas):
        c = self.core
        meas_in = np.array(meas, dtype=float)
        t = c.st[L.S_T]
        out = step(self, meas)
        prm = c.prm
        on = effm.law_inertia_ready(c.st[L.S_EFF_T], prm)
        ready = on and c.st[L.S_EFF_T] >= prm[pp.I_FDD_EST_T]
        inertia = c.scratch[L.W_INERTIA_LAW:L.W_INERTIA_LAW_END] if on else c.scratch[L.W_INERTIA:L.W_INERTIA_END]
        rows.append(np.concatenate([meas_in, [c.st[L.S_KAPPA]], inertia,
                                    [1.0 if on else prm[pp.I_FDD_I_HI],
                                     prm[pp.I_FDD_MDL_ERR] if ready else prm[pp.I_FDD_MDL_ERR0], t,
                                     c.st[L.S_INAIR]]]))
        states.append(c.fdd.copy())
        last["kal"], last["prm"] = c.kal.copy(), prm.copy()
        return out

    vehicle.Autopilot.step = recording_step
    try:
        run_inproc(sc, step_by_step=True)
    finally:
        vehicle.Autopilot.step = step
    rows, states = np.array(rows), np.array(states)
    k0 = int(np.flatnonzero(rows[:, INAIR] != 0.0)[0]) - 1
    return rows[k0:], last["kal"], last["prm"], states[k0:]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rotor", type=int, default=2, choices=(1, 2, 3, 4))
    ap.add_argument("--model-error", type=float, default=0.0)
    ap.add_argument("--fail-at", type=float, required=True, help="s")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    inputs, kal, prm, states = record(args.seed, args.rotor, args.model_error, args.fail_at)

    def check(k, _found, st):
        if not np.array_equal(st, states[k]):
            raise SystemExit(f"replay differs from the flight's FDD state at tick {k} (t = {inputs[k, T]:.3f} s)")

    replay(inputs, kal, prm, check)
    np.savez_compressed(args.out, inputs=inputs, kal=kal, t_fail=args.fail_at, rotor=args.rotor)
    print(f"{len(inputs)} ticks, replay identical to the flight; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
