"""How far the thrust must cone in a slow spin: a physical indicator per failure flight (issue 13).

    python tools/ft_coning.py DUMP.csv --spec SPEC --seed N [--bins 0,1,2,3,4,6] [--out CSV]

DUMP.csv is what ``tools/ft_compare.py --dump`` wrote for that spec and seed (index, rotor,
torque, correct, survived, max_dev, switch). For every flight whose detection was correct the
tool rebuilds the draw's true vehicle (the plant's model-error draw) and its extra inner-loop
torque, and computes, from the loss on, with no law at all:

* the spin's size r(t) from the yaw balance Izz r' = d m g - kr r + s tau_z(t) (eq. 1's yaw
  row, eq. 2: the pair carries the hover thrust m g, the rotor opposite the lost one idles;
  s = +1 for rotors 2 and 4 lost, whose pair (1, 3) spins the body positive, -1 for 1 and 3);
* in the phase where the idle rotor's one-sided torque cannot oppose the torque tau_u(t) on the
  axis the pair cannot torque (roll for rotors 2 and 4, pitch for 1 and 3), the least tilt of
  the rotation axis that balances it in a steady spin, |n*| = |tau_u| / hypot(kr r, (Izz - I_a) r^2)
  (I_a the pair's axis; laws/fault_tolerant.py ft_disturbance_equilibrium, here on the true
  vehicle), and the radius g min(|n*|, 1) / r^2 of the circle the thrust then drives;
* the indicator: the largest such radius from ``--skip`` s after the loss (the spin-up) to the end.

``--tumble DEG`` adds, for the flights whose indicator is 3 m or more, the relative equilibrium of
a tilted tumble (:func:`tumble_equilibrium`): the body turns at Omega about the world vertical
with its z axis tilted DEG from it, so the thrust's horizontal part g tan(DEG) circles at Omega.

It is a quasi-steady estimate, not a bound: a law that tumbles the vehicle (large actuated-axis
rates, whose gyroscopic moment (Izz - Iyy) q r is large even in a slow spin) is not held by it;
``tools/ft_open_loop.py --bound`` finds such sequences. It prints the flights and the losses
per indicator bin, and the losses below 3 m, those the indicator does not explain.
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from groundstation.harness.campaign.spec import draw, load_campaign, run_scenario  # noqa: E402
from groundstation.harness.scenario import inproc  # noqa: E402
from sitl_plant.disturbances import TORQUE_T_ON, disturbance_torque  # noqa: E402
from sitl_plant.events import apply_event  # noqa: E402

# '+' frame, eq. 2 (sitl_plant/dynamics.py): tau_p = l (f4 - f2), tau_q = l (f3 - f1),
# tau_r = d (f1 - f2 + f3 - f4). Per lost rotor: the sign of the spin its pair drives, the
# unactuated axis (0 roll, 1 pitch) and the sign of the idle (opposite) rotor's torque on it.
LAYOUT = {1: (-1.0, 1, +1.0), 2: (+1.0, 0, +1.0), 3: (-1.0, 1, -1.0), 4: (+1.0, 0, -1.0)}
WIDE_M = 3.0            # m: the campaigns' success bound; the indicator's "wide" circles
OUT_FIELDS = ["index", "rotor", "model_error", "torque", "cone_m", "r_min", "survived", "max_dev",
              "tumble_cone_m"]


def coning_indicator(airframe, rotor: int, torque_params, t_loss: float, *, horizon_s: float = 15.0,
                     skip_s: float = 1.5, dt: float = 0.005) -> tuple[float, float]:
    """(radius [m], least spin [rad/s]) of the module doc for one flight.

    airframe: the true vehicle (sitl_plant Airframe: m, Ixx, Iyy, Izz, kr, d, g); rotor: the lost
    one (1..4); torque_params: the plant's extra-torque parameter array (sitl_plant.disturbances
    torque_params); t_loss [s]: when the spin starts from 0. The spin is integrated by Euler steps
    of dt over horizon_s; the radius and the least spin are taken from skip_s on.
    """
    if rotor not in LAYOUT:
        raise ValueError(f"rotor must be 1..4, got {rotor!r}")
    a = airframe
    s, ua, idle_sign = LAYOUT[rotor]
    i_a = a.Iyy if ua == 0 else a.Ixx
    tau = np.zeros(3)
    r = 0.0
    radius, r_min = 0.0, math.inf
    for k in range(int(round(horizon_s / dt))):
        t = t_loss + k * dt
        disturbance_torque(torque_params, t, tau)
        r += dt * (a.d * a.m * a.g - a.kr * r + s * tau[2]) / a.Izz
        if k * dt < skip_s:
            continue
        r_min = min(r_min, r)
        tau_u = tau[ua]
        if tau_u * idle_sign > 0.0:          # the idle rotor's torque would add to it
            c = math.hypot(a.kr * r, (a.Izz - i_a) * r * r)
            n = min(1.0, abs(tau_u) / c) if c > 0.0 else 1.0
            radius = max(radius, a.g * n / max(r, 0.3) ** 2)
    return radius, r_min


def tumble_equilibrium(airframe, rotor: int, tau_u: float, tau_z: float, alpha: float) -> dict:
    """The relative equilibrium of a tilted tumble after the loss of ``rotor`` (1..4).

    The body turns at Omega [rad/s] about the world vertical with its z axis tilted alpha [rad]
    from it, towards the axis the pair cannot torque: body rates r = Omega cos(alpha) about z and
    w_u = Omega sin(alpha) about that axis (its sign the one whose drag the idle rotor's one-sided
    torque can meet), none about the pair's axis. In eq. 1 at steady rates:
      * vertical force: u_f cos(alpha) = m g, u_f = m g / cos(alpha) (pair and idle rotor);
      * the axis the pair cannot torque: kr w_u + |tau_u| = l f_idle (drag and a torque tau_u
        against, both on the idle rotor);
      * yaw: d (u_f - 2 f_idle) - |tau_z| = kr r (the pair's drag torque, the idle rotor's against
        it, a yaw torque tau_z against the spin);
      * the pair's axis: the gyroscopic moment |Izz - I_u| w_u r = l (f_b - f_a).
    Returns r, omega [rad/s], w_u [rad/s], f_idle [N], pair (each pair rotor's mean thrust [N]),
    diff (half the pair's thrust difference [N]), feasible (the pair inside [0, b w_max^2], a
    positive spin) and cone_m = g tan(alpha) / Omega^2 [m], the circle the thrust then drives.
    Quasi-steady: whether a law can enter and hold it is not in it.
    """
    if rotor not in LAYOUT:
        raise ValueError(f"rotor must be 1..4, got {rotor!r}")
    if not 0.0 < alpha < 0.5 * math.pi:
        raise ValueError(f"alpha must be in (0, pi/2) rad, got {alpha!r}")
    a = airframe
    i_u = a.Ixx if LAYOUT[rotor][1] == 0 else a.Iyy
    uf = a.m * a.g / math.cos(alpha)
    f_idle = 0.0
    r = omega = w_u = 0.0
    for _ in range(50):                      # the idle rotor's thrust and the spin, to a fixed point
        r = (a.d * (uf - 2.0 * f_idle) - abs(tau_z)) / a.kr
        omega = r / math.cos(alpha)
        w_u = omega * math.sin(alpha)
        f_idle = max(0.0, (a.kr * w_u + abs(tau_u)) / a.l)
    pair = 0.5 * (uf - f_idle)
    diff = abs(a.Izz - i_u) * abs(w_u * r) / (2.0 * a.l)
    f_max = a.b * a.w_max ** 2
    feasible = r > 0.0 and pair + diff <= f_max and pair - diff >= 0.0
    cone = a.g * math.tan(alpha) / omega ** 2 if omega > 0.0 else math.inf
    return {"r": r, "omega": omega, "w_u": w_u, "f_idle": f_idle, "pair": pair, "diff": diff,
            "feasible": feasible, "cone_m": cone}


def torque_extremes(torque_params, rotor: int, period_s: float = 2.0 * math.pi, n: int = 400):
    """Largest |tau_u| (the axis the pair cannot torque) and |tau_z| [N m] of the extra torque
    over one period [s] (its worst phase, held)."""
    ua = LAYOUT[rotor][1]
    tau = np.zeros(3)
    hi_u = hi_z = 0.0
    for k in range(n):
        disturbance_torque(torque_params, torque_params[TORQUE_T_ON] + k * period_s / n, tau)
        hi_u = max(hi_u, abs(tau[ua])); hi_z = max(hi_z, abs(tau[2]))
    return hi_u, hi_z


def flight_world(spec, index: int):
    """(draw, true airframe, extra-torque parameters) of failure run ``index`` of ``spec``."""
    d = draw(spec, index)
    sc = run_scenario(spec, d, spec.controllers[0])
    world = inproc.make_world(sc)
    for ev in sc.events:              # the flight's extra torque, as the runner applies it
        if ev.kind == "torque":
            apply_event(world, ev)
    return d, world.true_airframe, world.torque_params


def table(rows, bins) -> list[str]:
    """Lines: flights and losses per indicator bin, then the losses below 3 m."""
    out = []
    for lo, hi in zip(bins[:-1], bins[1:]):
        sel = [x for x in rows if lo <= x["cone_m"] < hi]
        lost = sum(not x["survived"] for x in sel)
        out.append(f"indicator [{lo:g}, {hi:g}) m: {len(sel):4d} flights, lost {lost:3d}")
    low = [x for x in rows if not x["survived"] and x["cone_m"] < WIDE_M]
    out.append(f"lost with an indicator below {WIDE_M:g} m: {len(low)} of "
               f"{sum(not x['survived'] for x in rows)}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dump", help="CSV of tools/ft_compare.py --dump")
    ap.add_argument("--spec", required=True)
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--bins", default="0,1,2,3,4,6", help="m, comma-separated; the last bin is open")
    ap.add_argument("--tumble", type=float, metavar="DEG",
                    help="the tilted tumble's equilibrium at this tilt, for the flights at 3 m or more")
    ap.add_argument("--out", help="CSV: " + ", ".join(OUT_FIELDS))
    a = ap.parse_args(argv)
    try:
        bins = [float(b) for b in a.bins.split(",")] + [math.inf]
        spec = replace(load_campaign(a.spec), seed=a.seed, fail_fraction=1.0)
        with open(a.dump, newline="") as fh:
            dumped = list(csv.DictReader(fh))
    except (OSError, ValueError) as e:
        print(f"ft_coning: {e}", file=sys.stderr)
        return 2
    need = {"index", "rotor", "model_error", "torque", "correct", "survived", "max_dev", "switch"}
    if not dumped or not need <= set(dumped[0]):
        print(f"ft_coning: {a.dump}: want the columns {sorted(need)} (tools/ft_compare.py --dump)",
              file=sys.stderr)
        return 2
    rows, worlds = [], {}
    for r in dumped:
        if r["correct"] != "True":
            continue
        _, airframe, torque = worlds[int(r["index"])] = flight_world(spec, int(r["index"]))
        cone, r_min = coning_indicator(airframe, int(r["rotor"]), torque, float(r["switch"]))
        rows.append({"index": int(r["index"]), "rotor": int(r["rotor"]), "model_error": r["model_error"],
                     "torque": r["torque"], "cone_m": cone, "r_min": r_min,
                     "survived": r["survived"] == "True", "max_dev": float(r["max_dev"]),
                     "tumble_cone_m": ""})
    print(f"spec {a.spec} seed {a.seed}: {len(rows)} correct detections, "
          f"{sum(not x['survived'] for x in rows)} lost")
    for line in table(rows, bins):
        print(line)
    if a.tumble is not None:
        wide = [x for x in rows if x["cone_m"] >= WIDE_M]
        cones = []
        for x in wide:
            _, airframe, torque = worlds[x["index"]]
            eq = tumble_equilibrium(airframe, x["rotor"], *torque_extremes(torque, x["rotor"]),
                                    math.radians(a.tumble))
            x["tumble_cone_m"] = eq["cone_m"] if eq["feasible"] else math.nan
            if eq["feasible"]:
                cones.append(eq["cone_m"])
            fate = "survived" if x["survived"] else "lost"
            print(f"  run {x['index']:4d} rotor {x['rotor']} e {x['model_error']}: indicator "
                  f"{x['cone_m']:5.2f} m, {fate}; tumble at {a.tumble:g} deg: "
                  f"Omega {eq['omega']:5.2f} rad/s, idle {eq['f_idle']:.2f} N, pair {eq['pair']:.2f} "
                  f"+- {eq['diff']:.2f} N, "
                  + (f"cone {eq['cone_m']:.2f} m" if eq["feasible"] else "not within the rotors' range"))
        if wide:
            med = float(np.median(cones)) if cones else math.nan
            print(f"tilted tumble at {a.tumble:g} deg: within the rotors' range for {len(cones)} of the "
                  f"{len(wide)} flights at {WIDE_M:g} m or more; its cone median {med:.2f} m, largest "
                  f"{max(cones) if cones else math.nan:.2f} m")
    if a.out:
        with open(a.out, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=OUT_FIELDS)
            w.writeheader()
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
