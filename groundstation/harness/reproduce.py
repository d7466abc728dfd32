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
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import importlib.util
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .scenario.spec import REPO_ROOT, Scenario, load_scenario

CONTROLLER_ORDER = ("ntsmc", "ntsmc-smd", "ntsmc-nde")
SCENARIO_FILES = ("paper_sudden_failure.toml", "paper_wind.toml")
SUDDEN, WIND = "paper_sudden_failure", "paper_wind"
DEFAULT_NOISE_LEVELS = (0.5, 1.0, 2.0, 4.0)

EST_START_S = 1.0          # estimation RMSE: skip the first second (estimator start-up)
CHATTER_HP_HZ = 2.0        # chattering: high-pass corner [Hz]
CHATTER_SETTLE_S = 2.0     # chattering: skip this long after the rotor failure [s]
FDD_CLAIM_MS = 10.0        # claim 1: the switch must come within this many ms
QUICK_WIND_WINDOW = (5.0, 10.0)   # quick mode: wind window moved here, run 12 s

DEFINITIONS = {
    "pos_err": "position error e(t) = |p_true(t) - p_ref(t)| [m], the autopilot's reference "
               "(the hover point), true (noise-free) position.",
    "pos_rmse_m / max_pos_err_m": "RMSE and maximum of e(t) over the whole run (t = 0 to the end, "
                                  "or to the crash).",
    "pos_rmse_wind_m / max_pos_err_wind_m": "the same inside the wind window [t_on, t_off) of "
                                            "the scenario's wind event.",
    "chatter_rate_rad_s": f"attitude chattering: RMS over both axes of the part of the true body "
                          f"rates p and q above {CHATTER_HP_HZ:g} Hz (4th-order Butterworth "
                          f"high-pass, zero-phase), from {CHATTER_SETTLE_S:g} s after the rotor "
                          f"failure to the end.  Body rates, not Euler angles, because the "
                          f"vehicle spins after the failure: a steady tilt then shows in roll "
                          f"and pitch as an oscillation at the spin rate, which is not chattering, "
                          f"while p and q are constant at the spinning equilibrium.",
    "chatter_angle_deg": f"secondary chattering measure: RMS over both axes of the part of the "
                         f"true roll and pitch angles above {CHATTER_HP_HZ:g} Hz [deg], same "
                         f"window.  Contains the spin-rate oscillation when the spin exceeds "
                         f"{CHATTER_HP_HZ:g} Hz (see yaw_rate_mean_rad_s).",
    "f_rmse_*_N": f"wind-force estimation RMSE: F_hat (fnde_* for the NDE, fsmd_* for the SMD, "
                  f"logged from every run since both estimators run in every controller) against "
                  f"the true wind force wind_* [N], pooled over the x and y components (the "
                  f"lateral wind), from {EST_START_S:g} s to the end; *_wind: inside the wind "
                  f"window.  F_hat also absorbs the outer-loop model error (mass, thrust "
                  f"coefficient, drag), so it is not zero where the wind is.",
    "g_rmse_*": f"inner-loop disturbance estimation RMSE [rad/s^2]: g_hat (gnde_*, gsmd_*) "
                f"against the true inner-loop disturbance g, pooled over p, q, r, from "
                f"{EST_START_S:g} s to the end.  g is what the autopilot's nominal model leaves "
                f"unexplained: g = omega_dot_true - f_nom(omega_true, w_true), with f_nom the "
                f"nominal body-rate dynamics of eq. 1 (airframe file's parameters, the "
                f"autopilot's packed MDL_* values) driven by the logged true rotor speeds, the "
                f"rotor the FDD has declared lost excluded (as the autopilot's model does). "
                f"omega_dot_true is evaluated analytically from the plant's equations (the "
                f"seeded true airframe, the rotor effectiveness of the scenario's events and "
                f"the logged disturbance torque dist_*), not by differentiating; as a check, "
                f"the forward difference of the logged true rates over each tick is compared "
                f"with the mean of the analytic omega_dot at the tick's two ends "
                f"(g_truth_fd_check_rad_s2: RMS difference; ticks with a fault event or "
                f"ground contact left out).",
    "fdd_latency_ms": "time from the injection of the rotor failure to the switch to the "
                      "fault-tolerant controller (metrics.score).",
    "crashed runs": "the log stops at the crash; a crashed run's numbers are computed over the "
                    "part that was flown and are marked with a dagger (†).  In a comparison of "
                    "errors (claims 2, 3, 4) a crashed run counts as worse than any run that did "
                    "not crash; if both compared runs crashed the claim cannot be shown and is "
                    "NOT HELD.",
}

DAGGER = "†"


class ReproduceError(Exception):
    """A user-facing error of reproduce (bad option, transport unavailable)."""


# ============================================================== scenarios and runs
def paper_scenarios(seed: int = 1, quick: bool = False) -> dict[str, Scenario]:
    """The two paper scenarios, seeded, noise on; ``quick`` shortens them (tests)."""
    out = {}
    for fname in SCENARIO_FILES:
        sc = load_scenario(REPO_ROOT / "scenarios" / fname)
        sc = sc.with_overrides(seed=seed)
        if sc.noise_scale <= 0:
            sc = dataclasses.replace(sc, noise_scale=1.0)
        if quick:
            sc = _shorten(sc)
        out[sc.name] = sc
    return out


def _shorten(sc: Scenario) -> Scenario:
    """Quick mode: 3.5 s after a late failure; a wind run is cut to 12 s with its wind moved to 5-10 s."""
    evs = list(sc.events)
    if any(e.kind == "wind" for e in evs):
        t_on, t_off = QUICK_WIND_WINDOW
        evs = [dataclasses.replace(e, t=min(e.t, t_on), t_on=t_on, t_off=t_off) if e.kind == "wind" else e
               for e in evs]
        return dataclasses.replace(sc, duration=t_off + 2.0, events=tuple(evs),
                                   score_window=(t_on, t_off))
    fail = sc.failure
    dur = (fail.t + 3.5) if fail is not None else min(sc.duration, 10.0)
    w = sc.score_window
    if w is not None:
        w = (min(w[0], 0.5 * dur), dur)
    return dataclasses.replace(sc, duration=min(sc.duration, dur), score_window=w)


def _wind_window(sc: Scenario):
    for e in sc.events:
        if e.kind == "wind" and e.form != "off":
            return (e.t_on, min(e.t_off, sc.duration))
    return None


def _run_one(sc: Scenario, transport: str):
    if transport == "inproc":
        from .scenario.inproc import run_inproc
        return run_inproc(sc)
    from .scenario import udp  # checked to exist before the jobs start
    res = udp.run_udp_full(sc) if hasattr(udp, "run_udp_full") else udp.run_udp(sc)
    if not hasattr(res, "log") or not hasattr(res, "report"):
        raise ReproduceError("run_udp returned no per-tick log (a RunResult with .report and .log is "
                             "needed for the figures and estimation metrics)")
    return res


def _job(args):
    """Worker: fly one scenario and analyse it; returns (key, metrics, log or None, g_true or None)."""
    key, sc, transport, keep_log = args
    res = _run_one(sc, transport)
    m, g_true = analyse_run(sc, res)
    if keep_log:
        return key, m, np.asarray(res.log, dtype=np.float32), g_true.astype(np.float32)
    return key, m, None, None


# ============================================================== analysis of one run
def _rmse(x) -> float | None:
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else None


def _effectiveness(sc: Scenario, t: np.ndarray, rate_hz: float) -> np.ndarray:
    """Rotor effectiveness per tick, as inproc.apply_event sets it (events at ceil(t rate))."""
    eff = np.ones((len(t), 4))
    for e in sorted(sc.events, key=lambda e: e.t):
        if e.kind in ("fail", "restore"):
            k0 = int(math.ceil(e.t * rate_hz - 1e-9))
            eff[k0:, e.rotor - 1] = e.effectiveness
    return eff


def inner_loop_truth(sc: Scenario, log: np.ndarray) -> tuple[np.ndarray, float | None]:
    """True inner-loop disturbance g (n, 3) [rad/s^2] and the finite-difference check (RMS).

    g = omega_dot_true - f_nom(omega_true, w_true, alive): see DEFINITIONS["g_rmse_*"].
    """
    from autopilot import model as md
    from autopilot.core import CONTROL_RATE_HZ
    from sitl_plant.airframe import load_airframe

    from .scenario.inproc import COL, build_params, make_world

    nominal = load_airframe(sc.airframe)
    prm = build_params(sc, nominal).pack()
    true_af = make_world(sc).true_airframe
    t = log[:, COL["t"]]
    p, q, r = (log[:, COL[f"true_{k}"]] for k in "pqr")
    w2 = log[:, [COL[f"w{i}"] for i in range(1, 5)]] ** 2
    tp_s, tq_s, tr_s = (np.array(s) for s in (md.TP_SIGN, md.TQ_SIGN, md.TR_SIGN))

    # nominal: the autopilot's model, the FDD-declared lost rotor excluded
    lost = log[:, COL["lost"]].astype(int)
    alive = np.ones_like(w2)
    for i in range(4):
        alive[lost == i + 1, i] = 0.0
    f_nom = prm[md.I_B] * w2 * alive
    l_n, d_n = prm[md.I_L], prm[md.I_D]
    ixx, iyy, izz, kr = prm[md.I_IXX], prm[md.I_IYY], prm[md.I_IZZ], prm[md.I_KR]
    tp, tq, tr = l_n * f_nom @ tp_s, l_n * f_nom @ tq_s, d_n * f_nom @ tr_s
    nom = np.column_stack([(-kr * p - q * r * (izz - iyy) + tp) / ixx,
                           (-kr * q - p * r * (ixx - izz) + tq) / iyy,
                           (-kr * r - p * q * (iyy - ixx) + tr) / izz])

    # truth: the plant's eq. 1 with the seeded true airframe, faults and disturbance torque
    a = true_af
    f_true = a.b * w2 * _effectiveness(sc, t, CONTROL_RATE_HZ)
    tp, tq, tr = a.l * f_true @ tp_s, a.l * f_true @ tq_s, a.d * f_true @ tr_s
    dp, dq, dr = (log[:, COL[f"dist_{k}"]] for k in "pqr")
    om_dot = np.column_stack([(-a.kr * p - q * r * (a.Izz - a.Iyy) + tp + dp) / a.Ixx,
                              (-a.kr * q - p * r * (a.Ixx - a.Izz) + tq + dq) / a.Iyy,
                              (-a.kr * r - p * q * (a.Iyy - a.Ixx) + tr + dr) / a.Izz])
    g = om_dot - nom
    check = None
    if len(t) > 4:
        # check: forward difference of the logged true rates over each tick against the
        # trapezoid mean of the analytic omega_dot at its two ends.  (Not a central
        # difference: the rotor command is held over a tick, so omega_dot has a kink at
        # every tick and a centred difference is off by ~dt/4 times the jump of its slope.)
        dt = 1.0 / CONTROL_RATE_HZ
        om = np.column_stack([p, q, r])
        fd = (om[1:] - om[:-1]) / dt
        trap = 0.5 * (om_dot[1:] + om_dot[:-1])
        eff = _effectiveness(sc, t, CONTROL_RATE_HZ)
        ok = np.all(eff[1:] == eff[:-1], axis=1)           # no fault event inside the tick
        z = log[:, COL["true_z"]]
        ok &= (z[1:] > 0.0) & (z[:-1] > 0.0)                # no ground contact
        check = _rmse((fd - trap)[ok]) if ok.any() else None
    return g, check


def _highpass(x: np.ndarray, fs: float) -> np.ndarray:
    from scipy.signal import butter, sosfiltfilt
    sos = butter(4, CHATTER_HP_HZ, btype="highpass", fs=fs, output="sos")
    return sosfiltfilt(sos, x, axis=0)


def analyse_run(sc: Scenario, res) -> tuple[dict, np.ndarray]:
    """Metrics of one run (see DEFINITIONS) and the true inner-loop disturbance series."""
    from autopilot.core import CONTROL_RATE_HZ

    from .scenario.inproc import COL

    log = np.asarray(res.log, dtype=float)
    rep = res.report
    c = lambda name: log[:, COL[name]]  # noqa: E731
    t = c("t")
    fs = CONTROL_RATE_HZ
    crashed = bool(rep["crashed"])
    end_t = float(t[-1]) if len(t) else 0.0
    m = dict(scenario=sc.name, controller=sc.controller, seed=sc.seed, noise_scale=sc.noise_scale,
             duration_s=sc.duration, flown_s=round(end_t + 1.0 / fs, 6), crashed=crashed,
             crash_reason=rep.get("crash_reason"), crash_time_s=round(end_t, 3) if crashed else None,
             failed_motor=rep.get("failed_motor"), injected_at_s=rep.get("injected_at_s"),
             fdd_motor=rep.get("fdd_motor"), fdd_latency_ms=rep.get("fdd_latency_ms"),
             false_alarms=rep.get("false_alarms"), transport=rep.get("transport"),
             wall_time_s=rep.get("wall_time_s"), realtime_factor=rep.get("realtime_factor"))
    lost = c("lost")
    m["fdd_switch_s"] = float(t[np.argmax(lost > 0)]) if np.any(lost > 0) else None
    err = np.linalg.norm(np.column_stack([c(f"true_{k}") - c(f"ref_{k}") for k in "xyz"]), axis=1)
    m["pos_rmse_m"] = _rmse(err)
    m["max_pos_err_m"] = float(err.max()) if len(err) else None
    ww = _wind_window(sc)
    m["wind_window_s"] = list(ww) if ww else None
    if ww:
        sel = (t >= ww[0] - 1e-9) & (t < ww[1] - 1e-9)
        m["pos_rmse_wind_m"] = _rmse(err[sel])
        m["max_pos_err_wind_m"] = float(err[sel].max()) if sel.any() else None
        m["wind_window_reached"] = bool(sel.any()) and not (crashed and end_t < ww[1] - 1e-3)
    # chattering
    t_inj = rep.get("injected_at_s")
    c0 = (t_inj if t_inj is not None else 0.0) + CHATTER_SETTLE_S
    sel = t >= c0 - 1e-9
    m["chatter_window_s"] = [c0, round(end_t, 3)]
    if sel.sum() >= int(fs):   # at least one second of data
        hp = _highpass(np.column_stack([c("true_p"), c("true_q")])[sel], fs)
        m["chatter_rate_rad_s"] = float(np.sqrt(np.mean(hp * hp)))
        hpa = _highpass(np.column_stack([c("true_phi"), c("true_theta")])[sel], fs)
        m["chatter_angle_deg"] = float(np.degrees(np.sqrt(np.mean(hpa * hpa))))
        m["yaw_rate_mean_rad_s"] = float(np.mean(c("true_r")[sel]))
    else:
        m["chatter_rate_rad_s"] = m["chatter_angle_deg"] = m["yaw_rate_mean_rad_s"] = None
    # estimation
    g_true, check = inner_loop_truth(sc, log)
    m["g_truth_fd_check_rad_s2"] = check
    est = t >= EST_START_S - 1e-9
    wsel = est & ((t >= ww[0] - 1e-9) & (t < ww[1] - 1e-9)) if ww else None
    for name, fcol, gcol in (("nde", "fnde", "gnde"), ("smd", "fsmd", "gsmd")):
        ef = np.column_stack([c(f"{fcol}_{k}") - c(f"wind_{k}") for k in "xy"])
        eg = np.column_stack([c(f"{gcol}_{k}") for k in "pqr"]) - g_true
        m[f"f_rmse_{name}_N"] = _rmse(ef[est])
        for j, k in enumerate("xy"):
            m[f"f_rmse_{name}_{k}_N"] = _rmse(ef[est, j])
        if ww:
            m[f"f_rmse_{name}_wind_N"] = _rmse(ef[wsel])
        m[f"g_rmse_{name}"] = _rmse(eg[est])
        for j, k in enumerate("pqr"):
            m[f"g_rmse_{name}_{k}"] = _rmse(eg[est, j])
    return m, g_true


# ============================================================== tables
# (header, key, decimals); decimals None: not a number (formatted by _cell)
FLIGHT_COLUMNS = [
    ("controller", "controller", None),
    ("crashed", "crashed", None),
    ("FDD rotor", "fdd_motor", None),
    ("FDD switch [s]", "fdd_switch_s", 3),
    ("FDD latency [ms]", "fdd_latency_ms", 1),
    ("FDD false alarms", "false_alarms", None),
    ("pos RMSE [m]", "pos_rmse_m", 3),
    ("max pos err [m]", "max_pos_err_m", 3),
    ("pos RMSE wind [m]", "pos_rmse_wind_m", 3),
    ("max pos err wind [m]", "max_pos_err_wind_m", 3),
    ("chatter p,q [rad/s]", "chatter_rate_rad_s", 4),
    ("chatter roll,pitch [deg]", "chatter_angle_deg", 3),
    ("mean yaw rate [rad/s]", "yaw_rate_mean_rad_s", 2),
]
ESTIMATION_COLUMNS = [
    ("controller", "controller", None),
    ("F RMSE NDE [N]", "f_rmse_nde_N", 4),
    ("F RMSE SMD [N]", "f_rmse_smd_N", 4),
    ("F RMSE NDE wind [N]", "f_rmse_nde_wind_N", 4),
    ("F RMSE SMD wind [N]", "f_rmse_smd_wind_N", 4),
    ("g RMSE NDE [rad/s^2]", "g_rmse_nde", 4),
    ("g RMSE SMD [rad/s^2]", "g_rmse_smd", 4),
]
SWEEP_COLUMNS = [
    ("noise scale", "noise_scale", 2),
    ("F NDE, ntsmc-nde [N]", "f_nde_own", 4),
    ("F SMD, ntsmc-smd [N]", "f_smd_own", 4),
    ("g NDE, ntsmc-nde [rad/s^2]", "g_nde_own", 4),
    ("g SMD, ntsmc-smd [rad/s^2]", "g_smd_own", 4),
    ("F NDE, ntsmc [N]", "f_nde_open", 4),
    ("F SMD, ntsmc [N]", "f_smd_open", 4),
    ("g NDE, ntsmc [rad/s^2]", "g_nde_open", 4),
    ("g SMD, ntsmc [rad/s^2]", "g_smd_open", 4),
    ("crashed", "crashed", None),
]


def _fmt(v, nd):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{v:.{nd}f}"


def _cell(key, v, nd, crashed):
    if key == "false_alarms":
        return "n/a" if v is None else str(v)
    if key == "crashed":
        return v if isinstance(v, str) else ("no" if not v else "yes")
    if nd is None:
        return "none" if v is None else str(v)
    s = _fmt(v, nd)
    return s + " " + DAGGER if crashed and s != "n/a" else s


def _crash_text(m) -> str:
    if not m["crashed"]:
        return "no"
    return f"yes (t = {m['crash_time_s']:.2f} s)"


def _table(tid, columns, rows, crashed_keys) -> tuple[str, dict]:
    """Markdown table and its JSON record (raw values in column order).

    crashed_keys: per row, the set of keys whose value comes from a crashed run (marked †).
    """
    cols = [c for c in columns]
    header = [h for h, _, _ in cols]
    lines = [f"<!-- table: {tid} -->", "| " + " | ".join(header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    raw = []
    flags = []
    for row, ck in zip(rows, crashed_keys):
        vals = [row.get(k) for _, k, _ in cols]
        raw.append(vals)
        fl = [k in ck for _, k, _ in cols]
        flags.append(fl)
        lines.append("| " + " | ".join(_cell(k, v, nd, f) for (_, k, nd), v, f in zip(cols, vals, fl)) + " |")
    rec = dict(id=tid, header=header, keys=[k for _, k, _ in cols], decimals=[nd for _, _, nd in cols],
               crashed=flags, rows=raw)
    return "\n".join(lines), rec


def _scenario_columns(columns, sc_has_wind):
    if sc_has_wind:
        return columns
    return [c for c in columns if "wind" not in c[1]]


# ============================================================== claims
def _worse_or_crash(a, b, key):
    """Is run a better (smaller key) than run b, with 'crashed is worst'?  Returns (bool|None, note)."""
    if a["crashed"] and b["crashed"]:
        return False, "both crashed"
    if a["crashed"]:
        return False, f"{a['controller']} crashed"
    if b["crashed"]:
        return True, f"counted better: {b['controller']} crashed, {a['controller']} did not"
    va, vb = a.get(key), b.get(key)
    if va is None or vb is None:
        return False, "no value"
    return va < vb, ""


def _v(x, nd=3):
    return _fmt(x, nd)


def _dg(run, key):
    return DAGGER if run["crashed"] and run.get(key) is not None else ""


def _crash_note(runs):
    crashed = [f"{r['scenario']}/{r['controller']} at {r['crash_time_s']:.2f} s" for r in runs if r["crashed"]]
    return f" Depends on crashed run(s): {', '.join(crashed)}." if crashed else ""


def evaluate_claims(runs: dict, sweep: dict | None) -> list[dict]:
    """One record per claim of section 4: id, claim, verdict, line, numbers."""
    out = []
    S, W = runs.get(SUDDEN, {}), runs.get(WIND, {})

    # (1) FDD
    rs = [S[c] for c in CONTROLLER_ORDER if c in S]
    ok = bool(rs) and all(r["fdd_motor"] == r["failed_motor"] == 2 and r["fdd_latency_ms"] is not None
                          and r["fdd_latency_ms"] <= FDD_CLAIM_MS and not r["false_alarms"] for r in rs)
    parts = [f"{r['controller']}: rotor {r['fdd_motor'] if r['fdd_motor'] else 'none'} at "
             f"{_v(r['fdd_switch_s'], 3)} s, latency {_v(r['fdd_latency_ms'], 1)} ms, "
             f"false alarms {r['false_alarms']}" for r in rs]
    wparts = [f"{W[c]['controller']} {_v(W[c]['fdd_latency_ms'], 1)} ms" for c in CONTROLLER_ORDER if c in W]
    late = [r for r in rs if r["crashed"] and r["fdd_latency_ms"] is not None]
    early = [r for r in rs if r["crashed"] and r["fdd_latency_ms"] is None]
    note = ""
    if late:
        note += (" The switch came before the crash in " + ", ".join(
            f"{r['controller']} (crashed at {r['crash_time_s']:.2f} s)" for r in late) + ".")
    if early:
        note += (" Depends on crashed run(s) without a correct switch: " + ", ".join(
            f"{r['controller']} (crashed at {r['crash_time_s']:.2f} s)" for r in early) + ".")
    out.append(dict(id=1, claim=f"The FDD switches from the fault-free to the fault-tolerant controller "
                                f"after M2 fails (within ~{FDD_CLAIM_MS:g} ms).",
                    verdict="HELD" if ok else "NOT HELD",
                    numbers=dict(sudden={r["controller"]: r["fdd_latency_ms"] for r in rs},
                                 wind={c: W[c]["fdd_latency_ms"] for c in W}),
                    detail=f"sudden failure, M2 at {rs[0]['injected_at_s'] if rs else '?'} s: " + "; ".join(parts)
                           + (f". Wind scenario (M2 lost at 0 s): " + ", ".join(wparts) if wparts else "") + "."
                           + note))

    # (2), (4): position error, estimator variants vs pure NTSMC
    for cid, R, key, what in ((2, S, "pos_rmse_m", "position RMSE over the sudden-failure run"),
                              (4, W, "pos_rmse_wind_m", "position RMSE inside the wind window")):
        if not R:
            continue
        base = R["ntsmc"]
        res = {}
        bits = []
        for cn in ("ntsmc-smd", "ntsmc-nde"):
            better, why = _worse_or_crash(R[cn], base, key)
            res[cn] = better
            bits.append(f"{cn} {_v(R[cn][key])} m{_dg(R[cn], key)}"
                        f" ({'<' if better else 'not <'} ntsmc{', ' + why if why else ''})")
        ok = all(res.values())
        wmax = ("; max error " + ", ".join(f"{c} {_v(R[c]['max_pos_err_wind_m' if cid == 4 else 'max_pos_err_m'])} m"
                                           for c in CONTROLLER_ORDER))
        claim = ("NTSMC-SMD and NTSMC-NDE have a smaller position error than pure NTSMC in the "
                 "sudden-failure case." if cid == 2 else
                 "Under the wind, NTSMC-SMD and NTSMC-NDE have a smaller position error inside the "
                 "wind window than pure NTSMC.")
        out.append(dict(id=cid, claim=claim, verdict="HELD" if ok else "NOT HELD",
                        numbers={c: R[c][key] for c in CONTROLLER_ORDER},
                        detail=f"{what}: ntsmc {_v(base[key])} m{_dg(base, key)}, "
                               + ", ".join(bits) + wmax + "." + _crash_note(R.values())))

    # (3) chattering, NTSMC-NDE vs NTSMC-SMD, both scenarios
    rs3 = []
    for name, RR in ((SUDDEN, S), (WIND, W)):
        if RR:
            better, why = _worse_or_crash(RR["ntsmc-nde"], RR["ntsmc-smd"], "chatter_rate_rad_s")
            rs3.append((name, better, why, RR))
    if rs3:
        ok3 = all(b for _, b, _, _ in rs3)
        det = "; ".join(
            f"{name}: ntsmc-nde {_v(RR['ntsmc-nde']['chatter_rate_rad_s'], 4)} vs ntsmc-smd "
            f"{_v(RR['ntsmc-smd']['chatter_rate_rad_s'], 4)} rad/s ({'<' if b else 'not <'}"
            f"{', ' + why if why else ''}; roll/pitch measure {_v(RR['ntsmc-nde']['chatter_angle_deg'])} vs "
            f"{_v(RR['ntsmc-smd']['chatter_angle_deg'])} deg)" for name, b, why, RR in rs3)
        runs3 = [RR[c] for _, _, _, RR in rs3 for c in ("ntsmc-smd", "ntsmc-nde")]
        out.append(dict(id=3, claim="NTSMC-NDE chatters less in attitude than NTSMC-SMD (both scenarios).",
                        verdict="HELD" if ok3 else "NOT HELD",
                        numbers={name: {c: RR[c]["chatter_rate_rad_s"] for c in ("ntsmc-smd", "ntsmc-nde")}
                                 for name, _, _, RR in rs3},
                        detail=f"chattering (RMS of p, q above {CHATTER_HP_HZ:g} Hz): " + det + "."
                               + _crash_note(runs3)))

    # (5) NDE RMSE < SMD RMSE (Fig. 12), wind scenario, each estimator in its own loop
    if W:
        nde, smd = W["ntsmc-nde"], W["ntsmc-smd"]
        f_ok = _lt(nde["f_rmse_nde_N"], smd["f_rmse_smd_N"])
        g_ok = _lt(nde["g_rmse_nde"], smd["g_rmse_smd"])
        same = []
        for name, RR in ((SUDDEN, S), (WIND, W)):
            for cn in CONTROLLER_ORDER:
                if cn in RR:
                    r = RR[cn]
                    same.append((_lt(r["f_rmse_nde_N"], r["f_rmse_smd_N"]), _lt(r["g_rmse_nde"], r["g_rmse_smd"])))
        nf = sum(a for a, _ in same); ng = sum(b for _, b in same)
        out.append(dict(id=5, claim="The NDE estimate has a lower RMSE than the SMD estimate (Fig. 12).",
                        verdict="HELD" if (f_ok and g_ok) else "NOT HELD",
                        numbers=dict(f_nde=nde["f_rmse_nde_N"], f_smd=smd["f_rmse_smd_N"],
                                     g_nde=nde["g_rmse_nde"], g_smd=smd["g_rmse_smd"],
                                     same_run_f_nde_lower=int(nf), same_run_g_nde_lower=int(ng),
                                     same_run_total=len(same)),
                        detail=f"wind scenario, each estimator in its own loop: wind force NDE "
                               f"{_v(nde['f_rmse_nde_N'], 4)} N vs SMD {_v(smd['f_rmse_smd_N'], 4)} N "
                               f"({'<' if f_ok else 'not <'}); inner loop NDE {_v(nde['g_rmse_nde'], 4)} vs "
                               f"SMD {_v(smd['g_rmse_smd'], 4)} rad/s^2 ({'<' if g_ok else 'not <'}). "
                               f"Same-run comparisons (both estimators on the same flight, all "
                               f"{len(same)} runs): NDE lower for the wind force in {nf}, for the inner "
                               f"loop in {ng}." + _crash_note([nde, smd])))

    # (6) noise sensitivity
    if sweep and len(sweep["rows"]) >= 2:
        rows = sweep["rows"]
        lo, hi = rows[0], rows[-1]
        inc = {k: _diff(hi[k], lo[k]) for k in ("f_nde_own", "f_smd_own", "g_nde_own", "g_smd_own",
                                                   "f_nde_open", "f_smd_open", "g_nde_open", "g_smd_open")}
        f_ok = _lt(inc["f_nde_own"], inc["f_smd_own"])
        g_ok = _lt(inc["g_nde_own"], inc["g_smd_own"])
        crashed = [f"{r['noise_scale']:g}x: {r['crashed']}" for r in rows if r["crashed"] != "no"]
        out.append(dict(id=6, claim="The NDE is less sensitive to sensor noise than the SMD (noise sweep).",
                        verdict="HELD" if (f_ok and g_ok) else "NOT HELD",
                        numbers=dict(levels=[r["noise_scale"] for r in rows], increase=inc),
                        detail=f"increase of the RMSE from {lo['noise_scale']:g}x to {hi['noise_scale']:g}x "
                               f"noise, each estimator in its own loop: wind force NDE "
                               f"{_v(inc['f_nde_own'], 4)} N vs SMD {_v(inc['f_smd_own'], 4)} N "
                               f"({'<' if f_ok else 'not <'}); inner loop NDE {_v(inc['g_nde_own'], 4)} vs "
                               f"SMD {_v(inc['g_smd_own'], 4)} rad/s^2 ({'<' if g_ok else 'not <'}). "
                               f"Same flight (ntsmc, neither estimate in the loop): wind force NDE "
                               f"{_v(inc['f_nde_open'], 4)} vs SMD {_v(inc['f_smd_open'], 4)} N; inner loop "
                               f"NDE {_v(inc['g_nde_open'], 4)} vs SMD {_v(inc['g_smd_open'], 4)} rad/s^2."
                               + (f" Depends on crashed run(s): {'; '.join(crashed)}." if crashed else "")))
    out.sort(key=lambda d: d["id"])
    for d in out:
        d["line"] = f"- **({d['id']}) {d['verdict']}**: {d['claim']} {d['detail']}"
    return out


def _lt(a, b) -> bool:
    return a is not None and b is not None and a < b


def _diff(a, b):
    return None if a is None or b is None else a - b


# ============================================================== noise sweep
def _sweep_rows(levels, sweep_runs) -> dict:
    rows = []
    for lv in levels:
        R = sweep_runs[lv]
        nde, smd, ol = R["ntsmc-nde"], R["ntsmc-smd"], R["ntsmc"]
        cr = [f"{c} at {R[c]['crash_time_s']:.2f} s" for c in CONTROLLER_ORDER if R[c]["crashed"]]
        rows.append(dict(noise_scale=lv, f_nde_own=nde["f_rmse_nde_N"], f_smd_own=smd["f_rmse_smd_N"],
                         g_nde_own=nde["g_rmse_nde"], g_smd_own=smd["g_rmse_smd"],
                         f_nde_open=ol["f_rmse_nde_N"], f_smd_open=ol["f_rmse_smd_N"],
                         g_nde_open=ol["g_rmse_nde"], g_smd_open=ol["g_rmse_smd"],
                         crashed="; ".join(cr) if cr else "no",
                         any_crashed=bool(cr),
                         crashed_keys=[k for k, cn in (("f_nde_own", "ntsmc-nde"), ("g_nde_own", "ntsmc-nde"),
                                                      ("f_smd_own", "ntsmc-smd"), ("g_smd_own", "ntsmc-smd"),
                                                      ("f_nde_open", "ntsmc"), ("f_smd_open", "ntsmc"),
                                                      ("g_nde_open", "ntsmc"), ("g_smd_open", "ntsmc"))
                                       if R[cn]["crashed"]]))
    return dict(scenario=WIND, levels=list(levels), rows=rows)


# ============================================================== figures
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


DPI = 90
CTRL_COLOR = {"ntsmc": "C0", "ntsmc-smd": "C1", "ntsmc-nde": "C2"}


def _title(m):
    s = f"{m['scenario']}: {m['controller']} (seed {m['seed']}, noise {m['noise_scale']:g}x)"
    if m["crashed"]:
        s += f"  CRASHED at t = {m['crash_time_s']:.2f} s"
    return s


def _mark(ax, m):
    if m["crashed"]:
        ax.axvline(m["crash_time_s"], color="r", lw=1.5, ls="-")
    if m.get("injected_at_s") is not None:
        ax.axvline(m["injected_at_s"], color="k", lw=0.8, ls=":")
    if m.get("wind_window_s"):
        ax.axvspan(*m["wind_window_s"], color="0.85", alpha=0.5, lw=0)


def fig_run(path, sc, m, log, g_true):
    """Figs 4-6 / 8-10: position, attitude, yaw, FDD, wind-force estimates of one run."""
    from .scenario.inproc import COL
    plt = _plt()
    c = lambda n: log[:, COL[n]]  # noqa: E731
    t = c("t")
    fig, ax = plt.subplots(5, 1, figsize=(9, 11), sharex=True)
    for k, col in zip("xyz", ("C0", "C1", "C2")):
        ax[0].plot(t, c(f"true_{k}"), col, lw=1.2, label=f"{k}")
        ax[0].plot(t, c(f"ref_{k}"), col, ls="--", lw=0.9, label=f"{k} ref")
    ax[0].set_ylabel("(a) position [m]")
    ax[0].legend(ncol=6, fontsize=8, loc="best")
    ax[1].plot(t, np.degrees(c("true_phi")), "C0", lw=0.8, label="roll phi")
    ax[1].plot(t, np.degrees(c("true_theta")), "C1", lw=0.8, label="pitch theta")
    ax[1].plot(t, np.degrees(c("phi_d")), "C0", ls="--", lw=0.6, alpha=0.7, label="phi desired")
    ax[1].plot(t, np.degrees(c("theta_d")), "C1", ls="--", lw=0.6, alpha=0.7, label="theta desired")
    ax[1].set_ylabel("(b) roll, pitch [deg]")
    ax[1].legend(ncol=4, fontsize=8, loc="best")
    ax[2].plot(t, c("true_psi"), "C4", lw=1.0, label="yaw psi")
    ax[2].set_ylabel("(b) yaw [rad]")
    ax2 = ax[2].twinx()
    ax2.plot(t, c("true_r"), "C3", lw=0.6, alpha=0.7, label="yaw rate r")
    ax2.set_ylabel("yaw rate [rad/s]")
    ax[2].legend(loc="upper left", fontsize=8); ax2.legend(loc="lower left", fontsize=8)
    for i in range(1, 5):
        ax[3].plot(t, np.clip(c(f"loe{i}"), -0.5, 1.5), lw=1, label=f"l_{i}")
    ax[3].set_ylabel("(c) FDD loss of\neffectiveness [-]")
    ax[3].set_ylim(-0.6, 1.6)
    if m.get("fdd_switch_s") is not None:
        ts = m["fdd_switch_s"]
        ax[3].axvline(ts, color="m", ls="--", lw=1)
        ax[3].text(ts, 1.35, f"  switch: rotor {m['fdd_motor']} at {ts:.3f} s", fontsize=8, color="m")
    ax[3].legend(ncol=4, fontsize=8, loc="center right")
    for k, col in zip("xy", ("C0", "C1")):
        ax[4].plot(t, c(f"wind_{k}"), col, lw=1.6, label=f"F{k} true")
        if m["controller"] in ("ntsmc", "ntsmc-nde"):
            ax[4].plot(t, c(f"fnde_{k}"), col, ls="--", lw=0.8, label=f"F{k} NDE")
        if m["controller"] in ("ntsmc", "ntsmc-smd"):
            ax[4].plot(t, c(f"fsmd_{k}"), col, ls=":", lw=0.8, label=f"F{k} SMD")
    ax[4].set_ylabel("(d) wind force [N]")
    ax[4].set_ylim(*_robust_ylim([c("wind_x"), c("wind_y"), c("fnde_x"), c("fnde_y")], pad=0.3))
    ax[4].legend(ncol=4, fontsize=8, loc="best")
    ax[4].set_xlabel("time [s]")
    for a in ax:
        _mark(a, m)
        a.grid(alpha=0.3)
    fig.suptitle(_title(m), fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _robust_ylim(arrs, pad=0.2):
    x = np.concatenate([np.asarray(a, float).ravel() for a in arrs])
    x = x[np.isfinite(x)]
    if not x.size:
        return (-1, 1)
    lo, hi = np.percentile(x, [0.5, 99.5])
    span = max(hi - lo, 1e-3)
    return lo - pad * span, hi + pad * span


def fig_y_overlay(path, name, runs, logs, what):
    """Figs 7 / 11: Y position of the three controllers."""
    from .scenario.inproc import COL
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4))
    for cn in CONTROLLER_ORDER:
        log = logs[cn]; m = runs[cn]
        lab = cn + (f" (crashed at {m['crash_time_s']:.2f} s)" if m["crashed"] else "")
        ax.plot(log[:, COL["t"]], log[:, COL["true_y"]], CTRL_COLOR[cn], lw=1.1, label=lab)
    m0 = runs[CONTROLLER_ORDER[0]]
    l0 = logs[max(logs, key=lambda k: len(logs[k]))]
    ax.plot(l0[:, COL["t"]], l0[:, COL["ref_y"]], "k--", lw=0.8, label="reference")
    if m0.get("injected_at_s") is not None and m0["injected_at_s"] > 0:
        ax.axvline(m0["injected_at_s"], color="k", ls=":", lw=0.8, label="M2 fails")
    if m0.get("wind_window_s"):
        ax.axvspan(*m0["wind_window_s"], color="0.85", alpha=0.6, lw=0, label="wind")
    for cn in CONTROLLER_ORDER:
        if runs[cn]["crashed"]:
            ax.axvline(runs[cn]["crash_time_s"], color=CTRL_COLOR[cn], ls="-", lw=0.8, alpha=0.6)
    ax.set_ylim(*_robust_ylim([logs[c][:, COL["true_y"]] for c in CONTROLLER_ORDER], pad=0.15))
    ax.set_xlabel("time [s]"); ax.set_ylabel("y position [m]")
    ax.set_title(f"{what}: Y position, three controllers")
    ax.grid(alpha=0.3); ax.legend(fontsize=8, loc="best")
    fig.tight_layout(); fig.savefig(path, dpi=DPI); plt.close(fig)


def fig_fdd(path, sc, runs, logs):
    """Fig. 4(c): l_1..l_4 of the sudden-failure runs, whole run and around the failure."""
    from .scenario.inproc import COL
    plt = _plt()
    fig, ax = plt.subplots(3, 2, figsize=(11, 8), sharey=True)
    t_fail = sc.failure.t if sc.failure is not None else 0.0
    z0, z1 = t_fail - 0.05, t_fail + 0.1
    for row, cn in enumerate(CONTROLLER_ORDER):
        m = runs[cn]; log = logs[cn]; t = log[:, COL["t"]]
        zoom = (t >= z0) & (t <= z1)
        for col, sel in ((0, slice(None)), (1, zoom)):
            a = ax[row, col]
            for i in range(1, 5):
                a.plot(t[sel], np.clip(log[sel, COL[f"loe{i}"]], -0.5, 1.5), lw=1, label=f"l_{i}",
                       marker="." if col == 1 else None, ms=3)
            a.axvline(t_fail, color="k", ls=":", lw=1,
                      label=f"M{sc.failure.rotor if sc.failure else '?'} fails"
                      + ("" if m.get("injected_at_s") is not None else " (not reached)"))
            if col == 1:
                a.set_xlim(z0, z1)
                if not zoom.any():
                    a.text(0.5, 0.5, f"crashed at {m['crash_time_s']:.2f} s,\nbefore the failure",
                           transform=a.transAxes, ha="center", va="center", color="r")
            if m.get("fdd_switch_s") is not None and (col == 0 or z0 <= m["fdd_switch_s"] <= z1):
                ts = m["fdd_switch_s"]
                lat = (f"+{m['fdd_latency_ms']:.1f} ms" if m.get("fdd_latency_ms") is not None
                       else f"rotor {m['fdd_motor']}, false alarm")
                a.axvline(ts, color="m", ls="--", lw=1, label=f"switch ({lat})")
            if m["crashed"] and col == 0:
                a.axvline(m["crash_time_s"], color="r", lw=1.2, label="crash")
            a.set_ylim(-0.6, 1.6); a.grid(alpha=0.3)
            a.set_title(f"{cn}" + (" - whole run" if col == 0 else " - around the failure")
                        + (" (CRASHED)" if m["crashed"] else ""), fontsize=10)
            if col == 0:
                a.set_ylabel("loss of effectiveness [-]\n(clipped to [-0.5, 1.5])", fontsize=9)
            if row == 2:
                a.set_xlabel("time [s]")
            a.legend(fontsize=7, loc="lower left", ncol=3, framealpha=0.9)
    fig.suptitle("FDD loss-of-effectiveness estimates l_1..l_4, sudden failure of M2 (Fig. 4c)")
    fig.tight_layout(); fig.savefig(path, dpi=DPI); plt.close(fig)


def fig_estimates(path, runs, logs, gtrue, kind):
    """Figs 9(c), 10(c): estimated vs true disturbance, SMD (ntsmc-smd run) and NDE (ntsmc-nde run)."""
    from .scenario.inproc import COL
    plt = _plt()
    comps = ("x", "y") if kind == "force" else ("p", "q", "r")
    fig, ax = plt.subplots(2, len(comps), figsize=(4.2 * len(comps) + 1, 6.5), sharex=True)
    for row, (cn, est) in enumerate((("ntsmc-smd", "smd"), ("ntsmc-nde", "nde"))):
        log = logs[cn]; t = log[:, COL["t"]]; m = runs[cn]
        for j, k in enumerate(comps):
            a = ax[row, j]
            if kind == "force":
                truth = log[:, COL[f"wind_{k}"]]; e = log[:, COL[f"f{est}_{k}"]]
                unit = "N"; lab = f"F_d{k}"
            else:
                truth = gtrue[cn][:, j]; e = log[:, COL[f"g{est}_{k}"]]
                unit = "rad/s^2"; lab = f"g_{k}"
            a.plot(t, truth, "k", lw=2.0, alpha=0.55, label=f"{lab} true")
            a.plot(t, e, CTRL_COLOR[cn], lw=0.7, label=f"{lab} {est.upper()} estimate")
            a.set_ylim(*_robust_ylim([truth, e[t >= EST_START_S]], pad=0.15))
            _mark(a, m); a.grid(alpha=0.3)
            a.set_title(f"{cn}: {lab}" + (" (CRASHED)" if m["crashed"] else ""), fontsize=10)
            a.set_ylabel(f"{lab} [{unit}]")
            if row == 1:
                a.set_xlabel("time [s]")
            a.legend(fontsize=7, loc="best")
    what = "wind force" if kind == "force" else "inner-loop disturbance"
    fig.suptitle(f"paper_wind: estimated vs true {what} (Figs 9c, 10c)")
    fig.tight_layout(); fig.savefig(path, dpi=DPI); plt.close(fig)


def fig_rmse_bars(path, runs):
    """Fig. 12: estimation RMSE of SMD and NDE, wind scenario, each in its own loop and on the ntsmc flight."""
    plt = _plt()
    W = runs[WIND]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    groups = (("force", ("x", "y"), "f_rmse_{e}_{k}_N", "wind force RMSE [N]", "F_d"),
              ("inner", ("p", "q", "r"), "g_rmse_{e}_{k}", "inner-loop disturbance RMSE [rad/s^2]", "g_"))
    for a, (_, comps, pat, ylab, pre) in zip(ax, groups):
        x = np.arange(len(comps))
        bars = (("SMD (ntsmc-smd run)", W["ntsmc-smd"], "smd", "C1", None),
                ("NDE (ntsmc-nde run)", W["ntsmc-nde"], "nde", "C2", None),
                ("SMD (ntsmc run)", W["ntsmc"], "smd", "C1", "//"),
                ("NDE (ntsmc run)", W["ntsmc"], "nde", "C2", "//"))
        wdt = 0.2
        for i, (lab, m, e, col, hatch) in enumerate(bars):
            vals = [m[pat.format(e=e, k=k)] or 0.0 for k in comps]
            lab2 = lab + (" CRASHED" if m["crashed"] else "")
            a.bar(x + (i - 1.5) * wdt, vals, wdt, color=col, hatch=hatch, edgecolor="k", lw=0.5,
                  alpha=1.0 if hatch is None else 0.55, label=lab2)
        a.set_xticks(x, [f"{pre}{k}" for k in comps])
        a.set_ylabel(ylab); a.grid(alpha=0.3, axis="y")
        a.legend(fontsize=7)
    fig.suptitle(f"paper_wind: estimation RMSE from {EST_START_S:g} s to the end (Fig. 12)")
    fig.tight_layout(); fig.savefig(path, dpi=DPI); plt.close(fig)


def fig_noise_sweep(path, sweep):
    plt = _plt()
    rows = sweep["rows"]
    lv = [r["noise_scale"] for r in rows]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for a, q, unit in ((ax[0], "f", "N"), (ax[1], "g", "rad/s^2")):
        crash_label = True
        for est, col in (("nde", "C2"), ("smd", "C1")):
            for kind, mk, ls, lab in (("own", "o", "-", f"{est.upper()} (ntsmc-{est} run)"),
                                      ("open", "s", "--", f"{est.upper()} (ntsmc run)")):
                key = f"{q}_{est}_{kind}"
                vals = [np.nan if r[key] is None else r[key] for r in rows]
                a.plot(lv, vals, col, marker=mk, ls=ls, alpha=1.0 if kind == "own" else 0.7, label=lab)
                cx = [x for x, v, r in zip(lv, vals, rows) if key in r["crashed_keys"]]
                cy = [v for v, r in zip(vals, rows) if key in r["crashed_keys"]]
                if cx:
                    a.plot(cx, cy, "rx", ms=10, mew=2, ls="none",
                           label="run crashed" if crash_label else None)
                    crash_label = False
        a.set_xscale("log", base=2)
        a.set_xticks(lv, [f"{v:g}x" for v in lv])
        a.set_xlabel("sensor noise scale [x default sigma]")
        a.set_ylabel(("wind force" if q == "f" else "inner-loop disturbance") + f" RMSE [{unit}]")
        a.grid(alpha=0.3); a.legend(fontsize=8)
    fig.suptitle("Noise sweep, paper_wind: estimation RMSE vs sensor noise"
                 + (" (red x: that run crashed)" if any(r["any_crashed"] for r in rows) else ""))
    fig.tight_layout(); fig.savefig(path, dpi=DPI); plt.close(fig)


# ============================================================== metadata
def _versions() -> dict:
    import importlib.metadata as im
    out = {"python": platform.python_version()}
    for pkg in ("ftsitl", "numpy", "scipy", "numba", "matplotlib"):
        try:
            out[pkg] = im.version(pkg)
        except im.PackageNotFoundError:
            out[pkg] = None
    return out


def _git() -> dict:
    def run(*a):
        try:
            p = subprocess.run(["git", *a], cwd=REPO_ROOT, capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return p.stdout.rstrip("\n") if p.returncode == 0 else None
    commit = run("rev-parse", "HEAD")
    commit = commit.strip() if commit else None
    dirty = run("status", "--porcelain", "--", "autopilot", "sitl_plant", "groundstation", "airframes",
                "scenarios")
    files = [ln[3:] for ln in dirty.splitlines()] if dirty else []
    return dict(commit=commit, uncommitted_files=[f for f in files if not f.endswith("/")] if commit else None,
                uncommitted_dirs=[f for f in files if f.endswith("/")] if commit else None)


def _scenario_meta(sc: Scenario) -> dict:
    from sitl_plant.airframe import load_airframe

    from .scenario.inproc import make_world
    nom = load_airframe(sc.airframe)
    tru = make_world(sc).true_airframe
    fail = sc.failure
    torque = [e for e in sc.events if e.kind == "torque"]
    return dict(
        name=sc.name, file=os.path.relpath(sc.source, REPO_ROOT) if os.path.isabs(sc.source) else sc.source,
        description=sc.description, duration_s=sc.duration, seed=sc.seed, model_error=sc.model_error,
        noise_scale=sc.noise_scale, airframe=os.path.relpath(sc.airframe, REPO_ROOT),
        initial_position=list(sc.initial_position),
        failure=dict(rotor=fail.rotor, t_s=fail.t, effectiveness=fail.effectiveness) if fail else None,
        wind_window_s=list(_wind_window(sc)) if _wind_window(sc) else None,
        torque_disturbance=[dict(form=e.form, amplitude_Nm=e.amplitude, t_on_s=e.t_on,
                                 t_off_s=None if math.isinf(e.t_off) else e.t_off) for e in torque],
        params=dict(sc.params),
        true_vs_nominal={k: [getattr(nom, k), getattr(tru, k)] for k in
                         ("m", "Ixx", "Iyy", "Izz", "kt", "kr", "b", "d")},
    )


def _autopilot_meta(sc: Scenario) -> dict:
    from sitl_plant.airframe import load_airframe

    from .scenario.inproc import build_params
    ps = build_params(sc, load_airframe(sc.airframe))
    names = [n for n in ("NDE_W1", "NDE_W2", "NDE_ZETA", "NDE_IW1", "NDE_IW2", "SMD_MU0", "SMD_MU1",
                         "SMD_IMU0", "SMD_IMU1", "FDD_THRESH", "FDD_PERSIST", "FDD_F_MIN", "FDD_ISO",
                         "CTL_FT_LAW")]
    out = {}
    for n in names:
        try:
            out[n] = ps.get(n)
        except Exception:  # noqa: BLE001 - a renamed parameter is left out, not fatal
            pass
    return out


# ============================================================== main entry
def _check_transport(transport: str) -> None:
    if transport not in ("inproc", "udp"):
        raise ReproduceError(f"--transport: {transport!r} is not one of inproc, udp")
    if transport == "udp":
        try:
            found = importlib.util.find_spec("groundstation.harness.scenario.udp") is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            raise ReproduceError("--transport udp: groundstation.harness.scenario.udp (run_udp) does not exist yet; "
                                 "use --transport inproc")
        try:
            from .scenario.udp import run_udp  # noqa: F401
        except ImportError as e:
            raise ReproduceError(f"--transport udp is not available: {e}") from None


def _job_checked(j):
    try:
        return _job(j)
    except ReproduceError:
        raise
    except Exception as e:  # noqa: BLE001 - re-raised with the run named
        key = j[0]
        raise ReproduceError(f"run {key[0]} / {key[1]} / noise {key[2]:g}x failed: "
                             f"{type(e).__name__}: {e}") from e


def _run_jobs(jobs, workers, progress):
    results = {}
    if workers <= 1 or len(jobs) <= 1:
        for j in jobs:
            k, m, log, g = _job_checked(j)
            results[k] = (m, log, g)
            progress(m)
        return results
    import concurrent.futures as cf
    import multiprocessing as mp
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
        futs = [ex.submit(_job_checked, j) for j in jobs]
        for f in cf.as_completed(futs):
            k, m, log, g = f.result()
            results[k] = (m, log, g)
            progress(m)
    return results


def reproduce(out_dir, seed: int = 1, transport: str = "inproc",
              noise_levels=DEFAULT_NOISE_LEVELS, *, quick: bool = False, workers: int = 2,
              progress=None) -> dict:
    """Fly the paper's scenarios and the noise sweep, write report.md, results.json, figures.

    out_dir:      directory to write into (created).
    seed:         seed of every run (model-error draw, sensor noise).
    transport:    "inproc" or "udp" (groundstation.harness.scenario.udp.run_udp_full, which returns the
                  log too; the UDP runs are flown one at a time).
    noise_levels: sensor-noise scales (x the default sigmas) of the sweep of the wind scenario.
    quick:        shortened runs (sudden failure 11.5 s, wind 12 s with the wind at 5-10 s); for tests.
    workers:      processes flying the runs (2 on this machine).
    progress:     optional callable(metrics_dict) after each run.
    Returns the results dict (the content of results.json).
    """
    t_start = time.perf_counter()
    _check_transport(transport)
    if int(workers) < 1:
        raise ReproduceError(f"--workers must be at least 1, got {workers}")
    levels = tuple(sorted(float(x) for x in noise_levels))
    if not levels or any(not (math.isfinite(x) and x >= 0) for x in levels):
        raise ReproduceError(f"noise levels must be finite and >= 0, got {noise_levels!r}")
    if len(set(levels)) != len(levels):
        raise ReproduceError(f"noise levels repeat: {noise_levels!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    progress = progress or (lambda m: None)
    scs = paper_scenarios(seed, quick)

    # jobs: (scenario name, controller, noise); the wind runs at the scenario's own noise are shared
    jobs, keys = [], set()
    for name, sc in scs.items():
        for cn in CONTROLLER_ORDER:
            key = (name, cn, sc.noise_scale)
            keys.add(key)
            jobs.append((key, sc.with_overrides(controller=cn), transport, True))
    wsc = scs[WIND]
    for lv in levels:
        for cn in CONTROLLER_ORDER:
            key = (WIND, cn, lv)
            if key not in keys:
                keys.add(key)
                jobs.append((key, dataclasses.replace(wsc.with_overrides(controller=cn), noise_scale=lv),
                             transport, False))
    jobs.sort(key=lambda j: -j[1].duration)   # long runs first: better balance over the workers
    # a UDP run is already two processes (plant and autopilot in lockstep): fly them one at a time
    results = _run_jobs(jobs, 1 if transport == "udp" else workers, progress)
    t_runs = time.perf_counter() - t_start

    runs = {name: {cn: results[(name, cn, sc.noise_scale)][0] for cn in CONTROLLER_ORDER}
            for name, sc in scs.items()}
    logs = {name: {cn: results[(name, cn, sc.noise_scale)][1] for cn in CONTROLLER_ORDER}
            for name, sc in scs.items()}
    gtr = {name: {cn: results[(name, cn, sc.noise_scale)][2] for cn in CONTROLLER_ORDER}
           for name, sc in scs.items()}
    sweep_runs = {lv: {cn: results[(WIND, cn, lv)][0] for cn in CONTROLLER_ORDER} for lv in levels}
    sweep = _sweep_rows(levels, sweep_runs)
    claims = evaluate_claims(runs, sweep)

    # figures
    figs = []

    def fig(name, fn, *a):
        fn(out / name, *a)
        figs.append(name)

    for name, sc in scs.items():
        short = "sudden" if name == SUDDEN else "wind"
        for cn in CONTROLLER_ORDER:
            fig(f"fig_{short}_{cn}.png", fig_run, sc, runs[name][cn], logs[name][cn], gtr[name][cn])
        fig(f"fig_{short}_y_overlay.png", fig_y_overlay, name, runs[name], logs[name],
            "Sudden failure of M2 (Fig. 7)" if name == SUDDEN else "M2 lost, lateral wind (Fig. 11)")
    fig("fig_fdd_loe.png", fig_fdd, scs[SUDDEN], runs[SUDDEN], logs[SUDDEN])
    fig("fig_wind_force_estimates.png", fig_estimates, runs[WIND], logs[WIND], gtr[WIND], "force")
    fig("fig_inner_disturbance_estimates.png", fig_estimates, runs[WIND], logs[WIND], gtr[WIND], "inner")
    fig("fig_rmse_bars.png", fig_rmse_bars, runs)
    fig("fig_noise_sweep.png", fig_noise_sweep, sweep)

    from autopilot.core import CONTROL_RATE_HZ
    from sitl_plant import sensors as sn

    from .scenario.inproc import PHYSICS_RATE_HZ
    meta = dict(
        generated_utc=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC"),
        command=f"groundstation reproduce --out {out} --seed {seed} --transport {transport}"
                + (" --quick" if quick else ""),
        seed=seed, transport=transport, quick=quick, workers=workers,
        controllers=list(CONTROLLER_ORDER), noise_levels=list(levels),
        control_rate_hz=CONTROL_RATE_HZ, physics_rate_hz=PHYSICS_RATE_HZ,
        physics_integrator="RK4, rotor lag (eq. 4) exact over the step",
        sensor_sigma_1x=dict(position_m=sn.SIGMA_POSITION, velocity_m_s=sn.SIGMA_VELOCITY,
                             angle_rad=sn.SIGMA_ANGLE, rate_rad_s=sn.SIGMA_RATE,
                             rotor_speed_relative=sn.SIGMA_ROTOR_RELATIVE),
        versions=_versions(), git=_git(), n_runs=len(jobs),
        run_wall_s=round(t_runs, 2),
        sim_time_s=round(sum(m["flown_s"] for m, _, _ in results.values()), 2),
        autopilot_params=_autopilot_meta(scs[SUDDEN]),
    )
    results_doc = dict(
        meta=meta, definitions=DEFINITIONS,
        scenarios={name: dict(parameters=_scenario_meta(sc), runs=runs[name]) for name, sc in scs.items()},
        noise_sweep=dict(sweep, runs={f"{lv:g}": sweep_runs[lv] for lv in levels}),
        claims=claims, figures=figs, tables=[],
    )
    md = _report_md(results_doc, scs)
    meta["total_wall_s"] = round(time.perf_counter() - t_start, 2)
    md = md.replace("@@TOTAL_WALL@@", f"{meta['total_wall_s']:.1f}")
    (out / "report.md").write_text(md)
    (out / "results.json").write_text(json.dumps(_jsonable(results_doc), indent=1) + "\n")
    return results_doc


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating,)):
        x = float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, Path):
        return str(x)
    return x


# ============================================================== report
def _report_md(doc, scs) -> str:
    meta = doc["meta"]
    L = []
    claims = doc["claims"]
    held = sum(c["verdict"] == "HELD" for c in claims)
    L += ["# Reproduction of Hou, Lu, Tu (2020), section 4", "",
          f"Generated {meta['generated_utc']} by `{meta['command']}`: {meta['n_runs']} runs "
          f"({meta['sim_time_s']:.0f} s of simulated flight) in {meta['run_wall_s']:.1f} s, "
          f"@@TOTAL_WALL@@ s in all with the figures.",
          "Every number and figure below comes from the runs of that invocation.", "",
          f"**Claims of section 4: {held} of {len(claims)} HELD** (details at the end).", ""]
    if meta.get("quick"):
        L += ["> QUICK MODE: shortened runs (sudden failure 11.5 s; wind run 12 s with the wind moved to "
              "5-10 s). The numbers are not those of the paper's scenarios.", ""]
    # ---- what was run
    L += ["## What was run", ""]
    L += [f"- Controllers: {', '.join('`' + c + '`' for c in meta['controllers'])} (scenario "
          f"`controller`, via `Scenario.with_overrides`); transport `{meta['transport']}`; seed "
          f"{meta['seed']} for every run (model-error draw and sensor noise).",
          f"- Rates: physics {meta['physics_rate_hz']:g} Hz ({meta['physics_integrator']}), sensors and "
          f"control {meta['control_rate_hz']:g} Hz.",
          "- Sensor noise at 1x (white, 1 sigma): position {position_m:g} m, velocity {velocity_m_s:g} m/s, "
          "angles {a:.4f} rad ({ad:g} deg), body rates {rate_rad_s:g} rad/s, rotor speeds {r:g} % "
          "(multiplicative).".format(a=meta["sensor_sigma_1x"]["angle_rad"],
                                     ad=math.degrees(meta["sensor_sigma_1x"]["angle_rad"]),
                                     r=100 * meta["sensor_sigma_1x"]["rotor_speed_relative"],
                                     **meta["sensor_sigma_1x"]),
          f"- Noise sweep: the wind scenario with each controller at noise scales "
          f"{', '.join(f'{x:g}x' for x in meta['noise_levels'])}.",
          "- Autopilot estimator/FDD parameters: " + ", ".join(f"{k} = {v:g}" for k, v in
                                                              meta["autopilot_params"].items()) + ".",
          "- Versions: " + ", ".join(f"{k} {v}" for k, v in meta["versions"].items()) + ".",
          ]
    g = meta["git"]
    if g.get("commit"):
        s = f"- Git commit `{g['commit']}`"
        unc = (g.get("uncommitted_files") or []) + (g.get("uncommitted_dirs") or [])
        s += (f"; the working tree differs from it in: {', '.join('`' + f + '`' for f in unc)}." if unc
              else "; clean working tree for autopilot/, sitl_plant/, groundstation/, airframes/, scenarios/.")
        L.append(s)
    else:
        L.append("- Git commit: not available.")
    L += ["", "| scenario | file | duration [s] | rotor failure | wind window [s] | inner-loop torque | "
              "model error | noise |", "|---|---|---|---|---|---|---|---|"]
    for name, sd in doc["scenarios"].items():
        p = sd["parameters"]
        f = p["failure"]
        tq = "; ".join(f"{t['form']} {t['amplitude_Nm']:g} N m from {t['t_on_s']:g} s" for t in p["torque_disturbance"])
        L.append(f"| {name} | `{p['file']}` | {p['duration_s']:g} | "
                 f"{'M%d at %g s' % (f['rotor'], f['t_s']) if f else 'none'} | "
                 f"{'%g-%g' % tuple(p['wind_window_s']) if p['wind_window_s'] else 'none'} | {tq or 'none'} | "
                 f"{100 * p['model_error']:g} % | {p['noise_scale']:g}x |")
    L += ["", "True plant drawn for the seed (the same in both scenarios) against the nominal airframe "
              "the autopilot uses:", "",
          "| parameter | " + " | ".join(doc["scenarios"][SUDDEN]["parameters"]["true_vs_nominal"]) + " |",
          "|---|" + "---|" * len(doc["scenarios"][SUDDEN]["parameters"]["true_vs_nominal"])]
    tvn = doc["scenarios"][SUDDEN]["parameters"]["true_vs_nominal"]
    L.append("| nominal | " + " | ".join(f"{v[0]:.4g}" for v in tvn.values()) + " |")
    L.append("| true | " + " | ".join(f"{v[1]:.4g}" for v in tvn.values()) + " |")
    L.append("| true / nominal | " + " | ".join(f"{v[1] / v[0]:.3f}" for v in tvn.values()) + " |")
    # ---- definitions
    L += ["", "## Definitions", ""]
    L += [f"- **{k}**: {v}" for k, v in DEFINITIONS.items()]
    L += [f"- **In the tables**: `{DAGGER}` marks a number of a crashed run (computed over the flown "
          f"part); `n/a`: no sample (e.g. the run crashed before the wind window).", ""]
    # ---- per scenario tables
    tables = doc["tables"]
    for name, sd in doc["scenarios"].items():
        R = sd["runs"]
        sc = scs[name]
        has_wind = _wind_window(sc) is not None
        title = ("Sudden failure of M2 (section 4.1)" if name == SUDDEN else
                 "M2 lost from the start, lateral wind (section 4.2)")
        rows = []
        for cn in CONTROLLER_ORDER:
            row = dict(R[cn]); row["crashed"] = _crash_text(R[cn]); rows.append(row)
        crashed = [set(R[cn]) if R[cn]["crashed"] else set() for cn in CONTROLLER_ORDER]
        L += [f"## {title}: `{name}`", ""]
        L += [f"Flight ({'wind window %g-%g s' % tuple(R['ntsmc']['wind_window_s']) if has_wind else 'no wind'}"
              f"; chattering from {R['ntsmc']['chatter_window_s'][0]:g} s):", ""]
        md_t, rec = _table(f"{name}/flight", _scenario_columns(FLIGHT_COLUMNS, has_wind), rows, crashed)
        L += [md_t, ""]; tables.append(rec)
        L += [f"Estimation (RMSE from {EST_START_S:g} s; both estimators run in every controller, "
              f"the controller's name says which one is in its loop):", ""]
        md_t, rec = _table(f"{name}/estimation", _scenario_columns(ESTIMATION_COLUMNS, has_wind), rows, crashed)
        L += [md_t, ""]; tables.append(rec)
        chk = [R[cn]["g_truth_fd_check_rad_s2"] for cn in CONTROLLER_ORDER]
        L += ["Check of the true inner-loop disturbance (RMS of finite-difference minus analytic "
              "omega_dot, rad/s^2; see the definitions): " + ", ".join(f"{cn} {_fmt(v, 5)}" for cn, v in zip(CONTROLLER_ORDER, chk))
              + ".", ""]
        L += ["Figures: " + ", ".join(f"`{f}`" for f in _scenario_figures(name) if f in doc["figures"]) + ".", ""]
    # ---- noise sweep
    sw = doc["noise_sweep"]
    L += ["## Noise sweep (`paper_wind`)", "",
          "Estimation RMSE from 1 s to the end against the noise scale. `own`: the estimator's own "
          "closed loop (ntsmc-nde for the NDE, ntsmc-smd for the SMD); `ntsmc`: both estimators on the "
          "same ntsmc flight, where neither estimate is fed back.", ""]
    srows = sw["rows"]
    md_t, rec = _table("noise_sweep", SWEEP_COLUMNS, srows, [set(r["crashed_keys"]) for r in srows])
    L += [md_t, "", "Figure: `fig_noise_sweep.png`.", ""]
    tables.append(rec)
    # ---- claims
    L += ["## Claims of section 4", "",
          "One line per claim; HELD when the measured numbers support it. Where a claim does not "
          "hold here, it says so.", ""]
    L += [c["line"] for c in claims]
    L += ["", "## Figures", ""]
    L += [f"- `{f}`: {_FIG_CAPTIONS.get(f, '')}" for f in doc["figures"]]
    L.append("")
    return "\n".join(L)


def _scenario_figures(name):
    short = "sudden" if name == SUDDEN else "wind"
    figs = [f"fig_{short}_{cn}.png" for cn in CONTROLLER_ORDER] + [f"fig_{short}_y_overlay.png"]
    if name == SUDDEN:
        return figs + ["fig_fdd_loe.png"]
    return figs + ["fig_wind_force_estimates.png", "fig_inner_disturbance_estimates.png", "fig_rmse_bars.png"]


_FIG_CAPTIONS = {
    "fig_sudden_ntsmc.png": "sudden failure, NTSMC: position, attitude, yaw, FDD l_i, wind-force estimates (Fig. 4)",
    "fig_sudden_ntsmc-smd.png": "sudden failure, NTSMC-SMD (Fig. 5)",
    "fig_sudden_ntsmc-nde.png": "sudden failure, NTSMC-NDE (Fig. 6)",
    "fig_sudden_y_overlay.png": "sudden failure, Y position of the three controllers (Fig. 7)",
    "fig_wind_ntsmc.png": "wind, NTSMC (Fig. 8)",
    "fig_wind_ntsmc-smd.png": "wind, NTSMC-SMD (Fig. 9)",
    "fig_wind_ntsmc-nde.png": "wind, NTSMC-NDE (Fig. 10)",
    "fig_wind_y_overlay.png": "wind, Y position of the three controllers (Fig. 11)",
    "fig_fdd_loe.png": "FDD l_1..l_4 with the switch time, sudden failure (Fig. 4c)",
    "fig_wind_force_estimates.png": "estimated vs true wind force, SMD and NDE (Figs 9c, 10c)",
    "fig_inner_disturbance_estimates.png": "estimated vs true inner-loop disturbance, SMD and NDE",
    "fig_rmse_bars.png": "estimation RMSE of SMD and NDE per component (Fig. 12)",
    "fig_noise_sweep.png": "estimation RMSE vs sensor-noise scale",
}


# ============================================================== command line
def register(sub) -> None:
    p = sub.add_parser("reproduce", help="fly the paper's section 4 and write report.md, results.json, figures")
    p.add_argument("--out", default="reproduce", metavar="DIR", help="output directory (default ./reproduce)")
    p.add_argument("--seed", type=int, default=1, help="seed of every run (default 1)")
    p.add_argument("--transport", choices=["inproc", "udp"], default="inproc")
    p.add_argument("--workers", type=int, default=2, help="processes flying the runs (default 2)")
    p.add_argument("--quick", action="store_true", help="shortened runs (a smoke test, not the paper's numbers)")
    p.set_defaults(func=cli_main)


def cli_main(args) -> int:
    """Handler of `groundstation reproduce` (see :func:`register`)."""
    from ..commands import cli_fail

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


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use: groundstation reproduce --out DIR")
