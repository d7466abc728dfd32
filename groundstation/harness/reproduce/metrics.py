"""Metrics of one flight of the reproduction (see :data:`.definitions.DEFINITIONS`) and the
noise-sweep summary; pure functions of a scenario and its run's log (columns of
``groundstation.harness.scenario.inproc.COLUMNS``)."""
from __future__ import annotations

import math

import numpy as np

from ..scenario.metrics import position_error
from ..scenario.spec import Scenario
from .definitions import CHATTER_HP_HZ, CHATTER_SETTLE_S, CONTROLLER_ORDER, EST_START_S, WIND


def wind_window(sc: Scenario):
    """(t_on, t_off) in s of the scenario's wind (cut at its end), None without wind."""
    for e in sc.events:
        if e.kind == "wind" and e.form != "off":
            return (e.t_on, min(e.t_off, sc.duration))
    return None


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

    from ..scenario.inproc import COL, build_params, make_world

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

    from ..scenario.inproc import COL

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
    err = position_error(log, COL)
    m["pos_rmse_m"] = _rmse(err)
    m["max_pos_err_m"] = float(err.max()) if len(err) else None
    ww = wind_window(sc)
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


def sweep_rows(levels, sweep_runs) -> dict:
    """The noise sweep's rows, one per level: each estimator's RMSE in its own loop (``*_own``)
    and on the ntsmc flight, where neither is fed back (``*_open``), and which of them come
    from a crashed run (``crashed_keys``)."""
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
