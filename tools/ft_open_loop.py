"""How small could the deviation after a loss be? Open-loop rotor commands optimised (issue 13).

    python tools/ft_open_loop.py [--spec campaigns/judge/ft_law.toml] --seed N --index K
        [--horizon 2.5] [--knot 0.05] [--iters 80] [--pnorm 16] [--end-speed 0.5]
        [--bound [--h 0.01] [--tilt-max DEG] [--rate-max RAD_S] [--end-speed-bound 0.5]]

Flies failure run K of the campaign (its draw with ``fail_fraction = 1``) with the real
autopilot up to the tick the rotor is lost, keeps the plant's state there (World.snapshot), and
then searches the three working rotors' speed commands over the next ``--horizon`` s
(piecewise constant, one value per ``--knot`` s, each in [0, w_max]) for the smallest 3-D
deviation from the flight's own reference: the objective is the L^p mean of the deviation at
the knots (p = ``--pnorm``, a soft maximum) plus ``--end-speed`` s times the speed at the end
(so that a solution which only postpones the deviation, ending fast, does not count as better).
The rollouts run the plant alone (no sensors, no detection delay: the rotor commands act from
the loss on), with the turbulence off; the search (scipy L-BFGS-B, finite differences) starts
from the law's own commands, averaged over each knot.

``--bound`` instead solves for the least such bound D directly: multiple shooting on the
plant's equations written again in casadi (``least_bound``: |position - reference| <= D at every
interval end, the speed at the end at most ``--end-speed-bound``, optionally the tilt and the
roll/pitch rates limited throughout with ``--tilt-max`` / ``--rate-max``), solved by IPOPT from
the law's flight, and the targets found replayed on the plant itself (its 1 kHz RK4), which is
what checks the copy of the model.

What it can show: a command sequence that keeps the vehicle within a bound and ends nearly at
rest proves the bound reachable for that draw (by an open-loop, all-knowing controller). What
it cannot: the search is local, so failing to find one is evidence, not proof, that the bound
is out of reach.  Prints the law's closed-loop maximum, the law's commands replayed open loop,
and the optimised sequence's trajectory every 0.1 s.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from groundstation.harness.campaign.spec import draw, load_campaign, run_scenario  # noqa: E402
from groundstation.harness.scenario import inproc  # noqa: E402


class Problem:
    """The plant at the loss of one campaign draw, and rollouts of commands from there.

    Attributes: ``draw`` (the campaign's draw fields), ``law_max_dev`` [m] (the law's flight),
    ``work`` (0-based indices of the three working rotors), ``n_knots``, ``ticks_per_knot``,
    ``w_max`` [rad/s], ``law_x`` (the law's commands per knot over w_max, n_knots x 3, flattened),
    ``law_cmd`` (the same per tick [rad/s]), ``ref`` (the reference position [m] at each tick from
    the loss on, world frame), ``law_dev`` [m] and ``law_log`` (the law's deviation and log rows
    there), ``t_fail`` [s], ``world`` and ``snap`` (the plant and its state at the loss).
    ``params``: autopilot parameter overrides, (NAME, value) pairs, for the law flown to the loss
    and in its first commands after it.
    """

    def __init__(self, spec_path, seed: int, index: int, horizon_s: float, knot_s: float, params=()):
        spec = replace(load_campaign(spec_path), seed=seed, fail_fraction=1.0)
        self.draw = draw(spec, index)
        sc = run_scenario(spec, self.draw, spec.controllers[0])
        sc = replace(sc, params=sc.params + tuple(params))
        hz = inproc.CONTROL_RATE_HZ
        self.ticks_per_knot = max(1, int(round(knot_s * hz)))
        self.n_knots = max(1, int(round(horizon_s * hz / self.ticks_per_knot)))
        fail = [e for e in sc.events if e.kind == "fail"][0]
        k_fail = int(math.ceil(fail.t * hz - 1e-9))
        n_tick = self.n_knots * self.ticks_per_knot
        cmds, held = [], {}
        res = _fly_keeping_the_loss(sc, cmds, held)
        self.law_max_dev = res.report["max_pos_err_after_fail_m"]
        log, col = res.log, inproc.COL
        if len(log) < k_fail + n_tick + 1:
            raise ValueError("the flight ended (crash or duration) before the horizon did")
        self.ref = log[k_fail:k_fail + n_tick + 1, [col["ref_x"], col["ref_y"], col["ref_z"]]]
        self.law_dev = np.linalg.norm(
            log[k_fail:k_fail + n_tick + 1, [col["true_x"], col["true_y"], col["true_z"]]] - self.ref, axis=1)
        self.law_log = log[k_fail:k_fail + n_tick + 1]   # the law's flight from the loss (inproc.COL)
        self.t_fail = k_fail / hz
        self.world, self.snap = held["world"], held["snap"]
        lost = self.draw["rotor"] - 1
        self.work = [i for i in range(4) if i != lost]
        self.w_max = self.world.nominal_airframe.w_max
        self.law_cmd = np.array(cmds)[k_fail:k_fail + n_tick, self.work]   # per tick [rad/s]
        self.law_x = (self.law_cmd.reshape(self.n_knots, self.ticks_per_knot, 3).mean(axis=1)
                      / self.w_max).ravel()

    def rollout(self, x):
        """Commands x (n_knots x 3 flattened, over w_max, clipped to [0, 1]) from the loss ->
        (deviation [m] at the end of each knot (1e3 from a crash on), plant state (12) at
        the end of each knot flown)."""
        w = self.world
        w.restore(self.snap)
        w.set_turbulence(0.0)
        u = np.zeros(4)
        dev = np.full(self.n_knots, 1e3)
        states = []
        xs = np.clip(x, 0.0, 1.0).reshape(self.n_knots, 3) * self.w_max
        for j in range(self.n_knots):
            u[self.work] = xs[j]
            w.advance(u, inproc.STEPS_PER_TICK * self.ticks_per_knot)
            s = w.state.copy()
            k = (j + 1) * self.ticks_per_knot
            dev[j] = float(np.linalg.norm(s[0:3] - self.ref[k]))
            states.append(s)
            if w.crashed:
                break
        return dev, states

    def objective(self, x, pnorm: float, end_speed_s: float) -> float:
        """L^pnorm mean of the deviation at the knots [m] + end_speed_s x the speed at the end."""
        dev, states = self.rollout(x)
        j = float(np.mean(dev ** pnorm) ** (1.0 / pnorm))
        if end_speed_s > 0.0:
            end = float(np.linalg.norm(states[-1][3:6])) if len(states) == self.n_knots else 1e3
            j += end_speed_s * end
        return j

    def optimise(self, iters: int, pnorm: float, end_speed_s: float, step: float = 1e-3):
        """L-BFGS-B from the law's commands (forward differences of ``step``) -> scipy result."""
        def fun_grad(x):
            f0 = self.objective(x, pnorm, end_speed_s)
            g = np.empty_like(x)
            for i in range(len(x)):
                xp = x.copy()
                xp[i] += step
                g[i] = (self.objective(xp, pnorm, end_speed_s) - f0) / step
            return f0, g
        return minimize(fun_grad, self.law_x.copy(), jac=True, method="L-BFGS-B",
                        bounds=[(0.0, 1.0)] * len(self.law_x), options={"maxiter": iters})


def _body_rhs(ca, x, f3, work, prm, wind, tq):
    """Eq. 1 with eq. 2-3 (sitl_plant/dynamics.py body_derivative, written again here in casadi):
    x = the 12 body states, f3 = the three working rotors' thrusts [N] (work: their indices),
    wind [N, world] and tq [N m, body] held over the interval."""
    from sitl_plant.airframe import P_D, P_G, P_IXX, P_IYY, P_IZZ, P_KR, P_KT, P_L, P_M
    m, g, kt, kr = prm[P_M], prm[P_G], prm[P_KT], prm[P_KR]
    ixx, iyy, izz, arm, dd = prm[P_IXX], prm[P_IYY], prm[P_IZZ], prm[P_L], prm[P_D]
    f = [0.0, 0.0, 0.0, 0.0]
    for j, i in enumerate(work):
        f[i] = f3[j]
    uf = f[0] + f[1] + f[2] + f[3]
    tp, tqq, tr = arm * (f[3] - f[1]), arm * (f[2] - f[0]), dd * (f[0] - f[1] + f[2] - f[3])
    phi, th, psi, p, q, r = x[6], x[7], x[8], x[9], x[10], x[11]
    cph, sph, cth, sth, cps, sps = ca.cos(phi), ca.sin(phi), ca.cos(th), ca.sin(th), ca.cos(psi), ca.sin(psi)
    return ca.vertcat(
        x[3], x[4], x[5],
        ((cph * cps * sth + sph * sps) * uf - kt * x[3] + wind[0]) / m,
        ((cph * sth * sps - cps * sph) * uf - kt * x[4] + wind[1]) / m,
        (cth * cph * uf - m * g - kt * x[5] + wind[2]) / m,
        p + q * sph * sth / cth + r * cph * sth / cth,
        q * cph - r * sph,
        (q * sph + r * cph) / cth,
        (-kr * p - q * r * (izz - iyy) + tp + tq[0]) / ixx,
        (-kr * q - p * r * (ixx - izz) + tqq + tq[1]) / iyy,
        (-kr * r - p * q * (iyy - ixx) + tr + tq[2]) / izz)


def least_bound(pb: Problem, h: float = 0.01, end_speed: float = 0.5, end_tilt_deg: float = 30.0,
                theta_max_deg: float = 80.0, max_iter: int = 3000,
                tilt_max_deg: float | None = None, rate_max: float | None = None, hold_s: float = 0.01):
    """The smallest D such that some rotor speed targets keep |position - reference| <= D at
    every interval end from the loss to the horizon, on the plant's model written again in casadi
    (multiple shooting, RK4 on the body with the rotor lag exact at the stage times, as
    sitl_plant/world.py integrates it; intervals of h s, the targets held over each), ending with
    at most end_speed [m/s] and end_tilt_deg of tilt, |pitch| <= theta_max_deg (the Euler
    angles' singularity), height >= 0.1 m.  The plant's own draw (mass, inertia, drag, thrust and
    yaw coefficients), wind and torque at the interval starts; no turbulence and no sensor noise.
    IPOPT starts from the law's own flight.  For the first
    hold_s s (at least one interval) the targets are the law's own commands, averaged over each
    interval: what the autopilot flew while the FDD decided (2-14 ms) and at the switch.  -> dict: status,
    D [m], the targets [rad/s] (N x 3), and the real plant's deviation [m] at the interval ends
    when the targets are replayed on it (pb.world), which checks the model."""
    import casadi as ca

    from sitl_plant.airframe import P_B, P_K, P_TAU, P_WMAX, P_WMIN
    from sitl_plant.disturbances import disturbance_torque, wind_force

    hz = inproc.CONTROL_RATE_HZ
    ticks_h = max(1, int(round(h * hz)))
    h = ticks_h / hz
    n = (pb.n_knots * pb.ticks_per_knot) // ticks_h
    w = pb.world
    w.restore(pb.snap)
    prm = w.params.copy()
    x0 = np.concatenate([w.state.copy(), w.rotor_speed[pb.work]])
    b, tau, wmin, wmax = prm[P_B], prm[P_TAU], prm[P_WMIN], prm[P_WMAX]
    wind_arr, torque_arr = w.wind_params, w.torque_params
    ws = np.zeros((n, 3)); ts = np.zeros((n, 3)); v3 = np.zeros(3)
    for k in range(n):
        t = pb.t_fail + k * h
        wind_force(wind_arr, t, v3); ws[k] = v3
        disturbance_torque(torque_arr, t, v3); ts[k] = v3
    ref = pb.ref[::ticks_h][:n + 1]

    opti = ca.Opti()
    X = opti.variable(15, n + 1)
    U = opti.variable(3, n)
    D = opti.variable()
    opti.minimize(D + 1e-7 * ca.sumsqr(U[:, 1:] - U[:, :-1]))
    opti.subject_to(X[:, 0] == x0)
    dec = [1.0, math.exp(-0.5 * h / tau), math.exp(-h / tau)]
    for k in range(n):
        xk, wk, uk = X[0:12, k], X[12:15, k], U[:, k]
        wst = [uk + (wk - uk) * e for e in dec]
        f = [b * ws_ ** 2 for ws_ in wst]
        k1 = _body_rhs(ca, xk, f[0], pb.work, prm, ws[k], ts[k])
        k2 = _body_rhs(ca, xk + 0.5 * h * k1, f[1], pb.work, prm, ws[k], ts[k])
        k3 = _body_rhs(ca, xk + 0.5 * h * k2, f[1], pb.work, prm, ws[k], ts[k])
        k4 = _body_rhs(ca, xk + h * k3, f[2], pb.work, prm, ws[k], ts[k])
        opti.subject_to(X[0:12, k + 1] == xk + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4))
        opti.subject_to(X[12:15, k + 1] == wst[2])
        e = X[0:3, k + 1] - ref[k + 1]
        opti.subject_to(ca.sumsqr(e) <= D ** 2)
    opti.subject_to(opti.bounded(wmin, ca.vec(U), wmax))
    n_hold = min(n, max(1, int(math.ceil(hold_s / h - 1e-9))))
    law_cmd = np.clip(pb.law_cmd[:n * ticks_h].reshape(n, ticks_h, 3).mean(axis=1), wmin, wmax)
    for k in range(n_hold):
        opti.subject_to(U[:, k] == law_cmd[k])
    opti.subject_to(opti.bounded(-math.radians(theta_max_deg), X[7, :], math.radians(theta_max_deg)))
    opti.subject_to(X[2, :] >= 0.1)
    if tilt_max_deg is not None:   # no flips: the thrust axis within tilt_max_deg of up throughout
        opti.subject_to(ca.cos(X[6, :]) * ca.cos(X[7, :]) >= math.cos(math.radians(tilt_max_deg)))
    if rate_max is not None:       # |p|, |q| [rad/s] bounded throughout
        opti.subject_to(opti.bounded(-rate_max, ca.vec(X[9:11, :]), rate_max))
    opti.subject_to(ca.sumsqr(X[3:6, n]) <= end_speed ** 2)
    opti.subject_to(ca.cos(X[6, n]) * ca.cos(X[7, n]) >= math.cos(math.radians(end_tilt_deg)))
    opti.subject_to(D >= 0.0)
    col = inproc.COL
    lg = pb.law_log[::ticks_h][:n + 1]
    xs = np.column_stack([lg[:, col[c]] for c in ("true_x", "true_y", "true_z", "true_vx", "true_vy",
                          "true_vz", "true_phi", "true_theta", "true_psi", "true_p", "true_q", "true_r")]
                         + [lg[:, col[f"w{i + 1}"]] for i in pb.work])
    opti.set_initial(X, xs.T)
    opti.set_initial(U, xs[1:, 12:15].T)
    opti.set_initial(D, float(np.max(np.linalg.norm(xs[:, 0:3] - ref, axis=1))) + 0.1)
    opti.solver("ipopt", {"print_time": False}, {"max_iter": max_iter, "print_level": 0, "sb": "yes"})
    try:
        sol = opti.solve()
        status, get = "solved", sol.value
    except RuntimeError:
        status, get = "not solved: " + opti.stats()["return_status"], opti.debug.value
    u = np.array(get(U)).T.reshape(n, 3)
    d_val = float(get(D))
    # the targets replayed on the real plant (its rotors aim at K x the command, eq. 4)
    w.restore(pb.snap)
    w.set_turbulence(0.0)
    cmd = np.zeros(4)
    dev = np.zeros(n)
    for k in range(n):
        cmd[pb.work] = u[k] / prm[P_K]
        w.advance(cmd, inproc.STEPS_PER_TICK * ticks_h)
        dev[k] = float(np.linalg.norm(w.state[0:3] - ref[k + 1]))
    return {"status": status, "D": d_val, "targets": u, "plant_dev": dev, "h": h,
            "x": np.array(get(X)).T}


def _fly_keeping_the_loss(sc, cmds: list, held: dict):
    """The law's flight step by step, its rotor commands appended to cmds; held gets the world
    and its snapshot at the tick the rotor is lost (before the autopilot's step of that tick)."""
    base, real_apply = inproc.Autopilot, inproc.apply_event

    class Recording(base):
        def step(self, meas):
            out = super().step(meas)
            cmds.append(np.array(out, dtype=float))
            return out

    def apply_and_keep(world, ev):
        real_apply(world, ev)
        if ev.kind == "fail" and "snap" not in held:
            held["world"], held["snap"] = world, world.snapshot()
    inproc.Autopilot, inproc.apply_event = Recording, apply_and_keep
    try:
        return inproc.run_inproc(sc, step_by_step=True)
    finally:
        inproc.Autopilot, inproc.apply_event = base, real_apply


def _state_line(t, label, dev, s, w) -> str:
    """One printed line: time [s], a deviation [m], the plant state s (12) and rotor speeds w [rad/s]."""
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, math.cos(s[6]) * math.cos(s[7])))))
    speeds = " ".join(f"{v:4.0f}" for v in w)
    return (f"  {t:4.2f} s  {label} {dev:5.2f} m  tilt {tilt:5.1f} deg  p q r {s[9]:6.2f} {s[10]:6.2f} "
            f"{s[11]:5.2f} rad/s  v {s[3]:5.2f} {s[4]:5.2f} {s[5]:5.2f} m/s  w {speeds}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default=str(ROOT / "campaigns" / "judge" / "ft_law.toml"))
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--index", type=int, required=True)
    ap.add_argument("--horizon", type=float, default=2.5, help="s after the loss")
    ap.add_argument("--knot", type=float, default=0.05, help="s per command value")
    ap.add_argument("--iters", type=int, default=80)
    ap.add_argument("--pnorm", type=float, default=16.0)
    ap.add_argument("--end-speed", type=float, default=0.5, help="s: weight of the speed at the end")
    ap.add_argument("--end-speed-bound", type=float, default=0.5,
                    help="--bound: m/s, largest speed at the end")
    ap.add_argument("--bound", action="store_true",
                    help="the least bound by multiple shooting (casadi, IPOPT) instead of the search")
    ap.add_argument("--h", type=float, default=0.01, help="--bound: s per interval")
    ap.add_argument("--tilt-max", type=float, metavar="DEG", help="--bound: tilt limit throughout")
    ap.add_argument("--rate-max", type=float, metavar="RAD_S", help="--bound: |p|, |q| limit throughout")
    ap.add_argument("--hold", type=float, default=0.01, help="--bound: s of the law's own commands first")
    a = ap.parse_args(argv)
    t0 = time.time()
    pb = Problem(a.spec, a.seed, a.index, a.horizon, a.knot)
    d = pb.draw
    print(f"seed {a.seed} run {a.index}: rotor {d['rotor']} e {d['model_error']} speed {d['speed']:.2f} "
          f"torque {d['torque']} start {d['start']} fail_at {d['fail_at']:.2f} s; the law's max deviation "
          f"{pb.law_max_dev:.2f} m (over the horizon {pb.law_dev.max():.2f} m)")
    if a.bound:
        r = least_bound(pb, h=a.h, end_speed=a.end_speed_bound, tilt_max_deg=a.tilt_max, rate_max=a.rate_max,
                        hold_s=a.hold)
        x = r["x"]
        print(f"least bound ({r['status']}, {time.time() - t0:.0f} s; the law's commands for {a.hold} s, "
              f"then tilt <= {a.tilt_max} deg, |p|, |q| <= {a.rate_max} rad/s, end speed <= "
              f"{a.end_speed_bound} m/s): D {r['D']:.2f} m on the model; the targets replayed on the "
              f"plant: max {r['plant_dev'].max():.2f} m")
        every = max(1, int(round(0.1 / r["h"])))
        for k in range(every - 1, len(r["targets"]), every):
            # the model's state at the end of interval k, where plant_dev[k] is read
            print(_state_line((k + 1) * r["h"], "plant dev", r["plant_dev"][k], x[k + 1], r["targets"][k]))
        return 0
    dev0, st0 = pb.rollout(pb.law_x)
    print(f"the law's commands replayed open loop: max {dev0.max():.2f} m, speed at the end "
          f"{np.linalg.norm(st0[-1][3:6]):.2f} m/s, objective "
          f"{pb.objective(pb.law_x, a.pnorm, a.end_speed):.3f}")
    r = pb.optimise(a.iters, a.pnorm, a.end_speed)
    dev, states = pb.rollout(r.x)
    print(f"optimised ({r.nit} iterations, {time.time() - t0:.0f} s): max {dev.max():.2f} m at "
          f"{(int(np.argmax(dev)) + 1) * pb.ticks_per_knot / inproc.CONTROL_RATE_HZ:.2f} s, speed at the end "
          f"{np.linalg.norm(states[-1][3:6]):.2f} m/s, objective {r.fun:.3f}")
    xs = np.clip(r.x, 0.0, 1.0).reshape(pb.n_knots, 3) * pb.w_max
    every = max(1, int(round(0.1 * inproc.CONTROL_RATE_HZ / pb.ticks_per_knot)))
    for j in range(0, len(states), every):
        t = (j + 1) * pb.ticks_per_knot / inproc.CONTROL_RATE_HZ
        print(_state_line(t, "dev", dev[j], states[j], xs[j]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
